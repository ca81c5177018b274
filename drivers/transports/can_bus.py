"""CAN bus over python-can, the backend chosen by configuration.

``CanBusConfig(interface="socketcan", channel="can0")``, ``"virtual"`` (in-process, for
tests), ``"udp_multicast"`` (separate processes on one host, the HIL bench), ``"slcan"``
(``channel="/dev/ttyACM0"``), or any other python-can interface; ``options`` are passed on
to ``can.Bus`` unchanged (e.g. ``{"ttyBaudrate": 115200}`` for slcan).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import can
from pydantic import BaseModel, ConfigDict, Field, field_validator

from hal.transport import CanFilter, CanFrame, TransportError


class CanBusConfig(BaseModel):
    """Which CAN backend and channel to open."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    interface: str = Field(description="python-can interface name, e.g. 'socketcan'")
    channel: str | int | None = Field(default=None, description="e.g. 'can0', 'vcan0'")
    bitrate: int | None = Field(default=None, gt=0, description="nominal bit/s")
    fd: bool = Field(default=False, description="open in CAN FD mode")
    data_bitrate: int | None = Field(default=None, gt=0, description="FD data phase bit/s")
    receive_own_messages: bool = False
    options: dict[str, Any] = Field(default_factory=dict)

    @field_validator("interface")
    @classmethod
    def _known_interface(cls, value: str) -> str:
        if value not in can.VALID_INTERFACES:
            raise ValueError(
                f"interface {value!r} is not a python-can interface; "
                f"expected one of {sorted(can.VALID_INTERFACES)}"
            )
        return value


class PythonCanBus:
    """``hal.transport.CanBus`` on a python-can ``BusABC``."""

    __slots__ = ("_bus", "error_frames")

    def __init__(self, bus: can.BusABC) -> None:
        self._bus = bus
        self.error_frames = 0

    @classmethod
    def open(cls, config: CanBusConfig) -> PythonCanBus:
        """Open the bus that ``config`` names."""
        kwargs: dict[str, Any] = dict(config.options)
        if config.bitrate is not None:
            kwargs["bitrate"] = config.bitrate
        if config.data_bitrate is not None:
            kwargs["data_bitrate"] = config.data_bitrate
        if config.fd:
            kwargs["fd"] = True
        try:
            bus = can.Bus(
                interface=config.interface,
                channel=config.channel,
                receive_own_messages=config.receive_own_messages,
                **kwargs,
            )
        except (can.CanError, OSError, ValueError, ImportError) as error:
            raise TransportError(
                f"cannot open CAN interface {config.interface!r} channel {config.channel!r}: "
                f"{error}"
            ) from error
        return cls(bus)

    @property
    def bus(self) -> can.BusABC:
        """The underlying python-can bus."""
        return self._bus

    def send(self, frame: CanFrame) -> None:
        """Transmit ``frame``."""
        msg = can.Message(
            arbitration_id=frame.arbitration_id,
            data=frame.data,
            is_extended_id=frame.is_extended_id,
            is_fd=frame.is_fd,
            bitrate_switch=frame.bitrate_switch,
        )
        try:
            self._bus.send(msg)
        except (can.CanError, OSError) as error:
            raise TransportError(f"CAN send failed: {error}") from error

    def receive(self, timeout_s: float) -> CanFrame | None:
        """Next data frame within ``timeout_s`` (error and remote frames are skipped)."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = max(deadline - time.monotonic(), 0.0)
            try:
                msg = self._bus.recv(timeout=remaining)
            except (can.CanError, OSError) as error:
                raise TransportError(f"CAN receive failed: {error}") from error
            if msg is None:
                return None
            if msg.is_error_frame or msg.is_remote_frame:
                self.error_frames += 1
                if remaining <= 0.0:
                    return None
                continue
            return CanFrame(
                msg.arbitration_id,
                bytes(msg.data),
                msg.is_extended_id,
                msg.is_fd,
                msg.bitrate_switch,
                msg.timestamp,
            )

    def set_filters(self, filters: Sequence[CanFilter] | None) -> None:
        """Acceptance filters, passed to python-can (kernel filters on socketcan)."""
        if filters is None:
            self._bus.set_filters(None)
            return
        spec: list[Any] = []
        for f in filters:
            entry: dict[str, Any] = {"can_id": f.can_id, "can_mask": f.can_mask}
            if f.extended is not None:
                entry["extended"] = f.extended
            spec.append(entry)
        self._bus.set_filters(spec)

    def close(self) -> None:
        """Shut the bus down."""
        self._bus.shutdown()
