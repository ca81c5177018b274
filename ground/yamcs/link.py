"""Live telemetry to Yamcs: every packet the Bolas ground station decoded, forwarded.

The ground station deframes, checks (CRCs, headers) and archives what comes down; a
:class:`YamcsTmForwarder` registered on it (``GroundStation.forwarders``) sends each good
space packet, unchanged, as one UDP datagram to the instance's TM data link on loopback
(``ground.yamcs.instance``), where Yamcs decodes it with the MDB. :func:`check_reachable`
asks Yamcs's HTTP API first, so a run that should stream fails before it starts when
Yamcs is not there.
"""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.request
from dataclasses import dataclass
from urllib.parse import urlparse

from ground.yamcs.instance import Ports, YamcsUnavailableError


@dataclass(frozen=True, slots=True)
class YamcsEndpoint:
    """Where a Yamcs instance listens: HTTP API URL and the TM data link's UDP port."""

    url: str = f"http://127.0.0.1:{Ports().http}"
    tm_port: int = Ports().tm_udp
    instance: str = "bolas"

    @property
    def host(self) -> str:
        return urlparse(self.url).hostname or "127.0.0.1"


def parse_endpoint(text: str, tm_port: int = Ports().tm_udp) -> YamcsEndpoint:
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
    """Sends each packet handed to it to Yamcs's UDP TM link (counts what the OS refused)."""

    def __init__(self, endpoint: YamcsEndpoint) -> None:
        self.endpoint = endpoint
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.connect((endpoint.host, endpoint.tm_port))
        self.sent = 0
        self.failed = 0

    def __call__(self, module: int, packet: bytes) -> None:
        try:
            self._sock.send(packet)
            self.sent += 1
        except OSError:
            self.failed += 1

    def close(self) -> None:
        self._sock.close()
