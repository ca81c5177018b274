"""Live telemetry to Yamcs, and commands from it, through the Bolas ground station.

The ground station deframes, checks (CRCs, headers) and archives what comes down; a
:class:`YamcsTmForwarder` registered on it (``GroundStation.forwarders``) serves each
good space packet, unchanged and in order, to the instance's TCP TM data link on
loopback (``ground.yamcs.instance``), where Yamcs decodes it with the MDB. :func:`check_reachable`
asks Yamcs's HTTP API first, so a run that should stream fails before it starts when
Yamcs is not there. Commands go the other way through :class:`YamcsTcBridge`: Yamcs
encodes them from the MDB and sends them to the bridge, which hands them to the ground
station to be checked, numbered, signed and sent; Yamcs never holds a key.
"""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.request
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlparse

from drivers.ccsds.errors import DecodeError
from drivers.ccsds.pus import FunctionCall, decode_tc_payload
from ground.dictionary import Dictionary
from ground.yamcs.instance import Ports, YamcsUnavailableError


@dataclass(frozen=True, slots=True)
class YamcsEndpoint:
    """Where a Yamcs instance listens: HTTP API URL and the TM data link's UDP port."""

    url: str = f"http://127.0.0.1:{Ports().http}"
    tm_port: int = Ports().tm_tcp
    instance: str = "bolas"

    @property
    def host(self) -> str:
        return urlparse(self.url).hostname or "127.0.0.1"


def parse_endpoint(text: str, tm_port: int = Ports().tm_tcp) -> YamcsEndpoint:
    """``http://host:port`` (or ``host:port``) → endpoint; ``ValueError`` naming the text."""
    url = text if "://" in text else f"http://{text}"
    parsed = urlparse(url)
    if parsed.scheme not in ("http", "https") or not parsed.hostname or parsed.port is None:
        raise ValueError(f"--yamcs {text!r}: expected http://HOST:PORT of Yamcs's HTTP API")
    if not 1 <= tm_port <= 65535:
        raise ValueError(f"--yamcs-tm-port {tm_port}: expected 1..65535")
    return YamcsEndpoint(f"{parsed.scheme}://{parsed.hostname}:{parsed.port}", tm_port)


def check_reachable(endpoint: YamcsEndpoint, timeout_s: float = 5.0) -> dict[str, object]:
    """Yamcs's ``/api`` answer, and the instance exists; else :class:`YamcsUnavailableError`
    naming the URL and what failed."""
    try:
        with urllib.request.urlopen(f"{endpoint.url}/api", timeout=timeout_s) as reply:
            info = json.loads(reply.read().decode("utf-8"))
        with urllib.request.urlopen(
            f"{endpoint.url}/api/instances/{endpoint.instance}", timeout=timeout_s
        ) as reply:
            instance = json.loads(reply.read().decode("utf-8"))
    except (OSError, urllib.error.URLError, ValueError) as error:
        raise YamcsUnavailableError(
            f"Yamcs not reachable at {endpoint.url} (instance {endpoint.instance!r}): {error}"
        ) from None
    if instance.get("state") != "RUNNING":
        raise YamcsUnavailableError(
            f"Yamcs instance {endpoint.instance!r} at {endpoint.url} is {instance.get('state')}"
        )
    return info


class YamcsTmForwarder:
    """Serves the packets handed to it to Yamcs's TCP TM data link, losslessly.

    Listens on ``endpoint.tm_port`` (loopback); Yamcs's ``TcpTmDataLink`` connects and
    reads the CCSDS packets back to back. Packets handed over before Yamcs has connected
    (or while it reconnects) are kept in order and sent on connection; sending blocks
    while Yamcs's socket is full, so nothing is dropped (``pending`` counts the backlog).
    """

    def __init__(self, endpoint: YamcsEndpoint) -> None:
        self.endpoint = endpoint
        self._server = socket.create_server((endpoint.host, endpoint.tm_port), reuse_port=False)
        self._server.settimeout(0.0)
        self._conn: socket.socket | None = None
        self._backlog: deque[bytes] = deque()
        self.sent = 0
        self.failed = 0

    @property
    def pending(self) -> int:
        return len(self._backlog)

    def _accept(self) -> None:
        try:
            conn, _ = self._server.accept()
        except (BlockingIOError, TimeoutError):
            return
        conn.setblocking(True)
        self._conn = conn

    def _drain(self) -> None:
        if self._conn is None:
            self._accept()
        while self._conn is not None and self._backlog:
            try:
                self._conn.sendall(self._backlog[0])
            except OSError:  # Yamcs went away: keep the packet for its reconnection
                self.failed += 1
                self._conn.close()
                self._conn = None
                return
            self._backlog.popleft()
            self.sent += 1

    def __call__(self, module: int, packet: bytes) -> None:
        self._backlog.append(bytes(packet))
        self._drain()

    def wait_connected(self, timeout_s: float = 60.0) -> bool:
        """Wait for Yamcs's TM link to connect (it retries every few seconds)."""
        import time

        deadline = time.monotonic() + timeout_s
        while self._conn is None and time.monotonic() < deadline:
            self._accept()
            if self._conn is None:
                time.sleep(0.05)
        return self._conn is not None

    def flush(self, timeout_s: float = 60.0) -> bool:
        """Wait (for Yamcs to connect) until every packet is sent; True when none is left."""
        import time

        deadline = time.monotonic() + timeout_s
        while self._backlog and time.monotonic() < deadline:
            self._drain()
            if self._backlog:
                time.sleep(0.05)
        return not self._backlog

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
        self._server.close()


@dataclass(frozen=True, slots=True)
class YamcsCommand:
    """A command an operator issued in Yamcs, as the Bolas ground station will send it."""

    module: int
    command: str
    args: dict[str, object]


def parse_yamcs_tc(raw: bytes, dictionary: Dictionary) -> YamcsCommand:
    """The command in a TC[8,1] Yamcs encoded from the MDB (``ground.xtce``: CCSDS header,
    PUS-C TC header, opcode, typed arguments; no security header, no MAC: Yamcs holds no
    key). ``ValueError`` naming what does not fit; nothing here signs or sends."""
    raw = bytes(raw)
    if len(raw) < 6 + 5 + 4:
        raise ValueError(f"Yamcs TC of {len(raw)} B: shorter than the headers and an opcode")
    word = (raw[0] << 8) | raw[1]
    if word >> 13 != 0 or not word >> 12 & 1 or not word >> 11 & 1:
        raise ValueError(f"Yamcs TC header 0x{word:04x}: not a CCSDS TC with a secondary header")
    module = word & 0x7FF
    if (raw[7], raw[8]) != (8, 1):
        raise ValueError(f"Yamcs TC[{raw[7]},{raw[8]}]: only TC[8,1] is issued from Yamcs")
    try:
        call = decode_tc_payload(8, 1, raw[11:])
    except DecodeError as error:
        raise ValueError(f"Yamcs TC arguments do not decode: {error}") from None
    assert isinstance(call, FunctionCall)
    cmd = dictionary.command_by_opcode(call.opcode)
    if cmd is None:
        raise ValueError(f"Yamcs TC opcode {call.opcode} is not in the dictionary")
    if len(call.args) != len(cmd.args):
        raise ValueError(
            f"{cmd.name}: {len(call.args)} arguments from Yamcs, {len(cmd.args)} declared"
        )
    args = {a.name: v for a, (_, v) in zip(cmd.args, call.args, strict=True)}
    return YamcsCommand(module, cmd.name, args)


class YamcsTcBridge:
    """Receives what the Yamcs TC data link sends (UDP on loopback) and hands each command
    to ``send(module, command, args)`` — the Bolas ground station's authenticated path
    (``StationLink.send_command``: dictionary check, sequence number, HMAC; a critical
    command goes without its arm and is refused on board). Bad datagrams are counted in
    ``rejected`` with their reason, never sent."""

    def __init__(self, port: int, dictionary: Dictionary, host: str = "127.0.0.1") -> None:
        self.dictionary = dictionary
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.setblocking(False)
        self.received: list[YamcsCommand] = []
        self.rejected: list[str] = []
        #: the last datagrams as Yamcs sent them (newest last, at most 64)
        self.raw: deque[bytes] = deque(maxlen=64)

    def poll(self) -> list[YamcsCommand]:
        """Every command that arrived since the last poll (never waits)."""
        out = []
        while True:
            try:
                raw = self._sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            self.raw.append(raw)
            try:
                out.append(parse_yamcs_tc(raw, self.dictionary))
            except ValueError as error:
                self.rejected.append(str(error))
        self.received += out
        return out

    def pump(self, t_s: float, send: Callable[[int, str, dict[str, object], float], None]) -> int:
        """Poll, then ``send(module, command, args, t_s)`` each command (a ``ValueError``
        from the station, e.g. an argument out of range, is kept in ``rejected``)."""
        sent = 0
        for cmd in self.poll():
            try:
                send(cmd.module, cmd.command, cmd.args, t_s)
                sent += 1
            except ValueError as error:
                self.rejected.append(f"{cmd.command}: {error}")
        return sent

    def close(self) -> None:
        self._sock.close()
