"""The drivers' own typed errors. Decoders raise only these (all are ``ValueError``)."""

from __future__ import annotations


class ProtocolError(ValueError):
    """Base: bytes or a frame that do not decode to a valid message."""


class FrameError(ProtocolError):
    """Byte-stuffing or length error in a serial frame."""


class CrcError(ProtocolError):
    """A checksum did not match."""


class KissError(ProtocolError):
    """Malformed KISS frame (bad escape, missing command byte, bad SMACK CRC)."""


class CanDecodeError(ProtocolError):
    """A CAN frame that is not a known message of the DBC, or is malformed."""


class TransferError(ProtocolError):
    """A multi-frame transfer that is inconsistent, incomplete or fails its CRC-32."""


class MessageError(ProtocolError):
    """A well-framed payload whose message body does not parse."""
