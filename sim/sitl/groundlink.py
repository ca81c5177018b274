"""The ground segment of the SITL: a ``GroundStation`` with its SQLite archive, one
``RadioLink`` per module (``ground.link``: serialisation, latency, outages, loss), a
``StationLink`` and, with ``--procedure``, a ``ProcedureRunner``.

Over the air a packet travels as one KISS + SMACK frame (``drivers.ccsds.framing``), the
form the ground station deframes: what a module's radio transmits is framed onto the
downlink; uplink frames are deframed back into packets and handed to the module's radio
emulator as received over the air (its driver then passes them to the flight software).

Keys: each module's 32-byte link key is derived from the run's seed (SHA-256 of
``"bolas-sitl/<seed>/<module>"``; module 0: the swarm's crosslink key): an in-memory
simulation key, never written anywhere.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from drivers.ccsds.errors import DecodeError
from drivers.ccsds.framing import KissDeframer, encode_frame
from ground.archive import Archive
from ground.dictionary import Dictionary
from ground.link import LinkConfig, RadioLink
from ground.procedures import ProcedureRunner, StationLink, check_procedure, load_procedure
from ground.station import GroundStation


def sitl_key(seed: int, module: int) -> bytes:
    """The simulation link key of ``module`` for a run seeded ``seed`` (32 bytes)."""
    return hashlib.sha256(f"bolas-sitl/{seed}/{module}".encode()).digest()


class GroundSegment:
    """Ground station, links and procedure of one run (see the module docstring)."""

    def __init__(
        self,
        dictionary: dict[str, Any],
        modules: Iterable[int],
        archive_path: str | Path,
        seed: int,
        outages: list[tuple[float, float]] | None = None,
        procedure: str | Path | None = None,
    ) -> None:
        mods = list(modules)
        self.archive = Archive(archive_path)
        self.station = GroundStation(
            Dictionary.from_data(dictionary, "flight export"),
            {m: sitl_key(seed, m) for m in mods},
            self.archive,
        )
        cfg = LinkConfig(outages=list(outages or []))
        self.links = {m: RadioLink.create(m, cfg, cfg, seed=seed) for m in mods}
        self.station_link = StationLink(self.station, self.links)
        self._deframers = {m: KissDeframer() for m in mods}
        self.runner: ProcedureRunner | None = None
        if procedure is not None:
            checked = _checked(procedure, self.station, mods)
            self.runner = ProcedureRunner(checked, self.station_link)
        #: called with ``t_s`` at every ground step (live consoles: the Yamcs TC bridge)
        self.consoles: list[Any] = []
        self.downlinked = dict.fromkeys(mods, 0)
        self.uplinked = dict.fromkeys(mods, 0)
        self.uplink_bad = 0

    def on_air(self, module: int, t_s: float, packet: bytes) -> None:
        """A packet the module's radio transmitted at ``t_s``."""
        if packet:
            self.downlinked[module] += 1
            self.station_link.downlink_send(module, t_s, encode_frame(packet))

    def uplink_packets(self, module: int, t_s: float) -> list[bytes]:
        """Packets that reached ``module``'s antenna by ``t_s``."""
        link = self.station_link.links.get(module)
        if link is None:  # the station link's own error for an unknown module
            frames = self.station_link.uplink_deliveries(module, t_s)
        else:  # what ``uplink_deliveries`` does, without its two extra calls per frame
            arrived = link.uplink.poll(t_s)
            if not arrived:
                return []
            frames = [d.frame for d in arrived]
        out: list[bytes] = []
        for frame in frames:
            for item in self._deframers[module].feed(frame):
                if isinstance(item, DecodeError):
                    self.uplink_bad += 1  # the radio's CRC drops it: never reaches the host
                else:
                    out.append(item)
                    self.uplinked[module] += 1
        return out

    def step(self, t_s: float) -> None:
        """Archive what reached the ground; advance the procedure."""
        self.station_link.pump(t_s)
        for console in self.consoles:
            console(t_s)
        if self.runner is not None:
            self.runner.step(t_s)

    def report(self) -> dict[str, Any]:
        """Link counters and the procedure's report."""
        return {
            "downlinked_packets": {str(k): v for k, v in self.downlinked.items()},
            "uplinked_packets": {str(k): v for k, v in self.uplinked.items()},
            "links": {str(m): {"uplink": lk.uplink.stats.as_dict(),
                               "downlink": lk.downlink.stats.as_dict()}
                      for m, lk in self.links.items()},
            "decode": self.station.decode_counters(),
            "procedure": None if self.runner is None else self.runner.report(),
        }  # fmt: skip

    def close(self) -> None:
        self.archive.commit()
        self.archive.close()


def _checked(path: str | Path, station: GroundStation, modules: list[int]) -> Any:
    """The procedure of ``path``, checked before the run against the flight dictionary
    (commands, arguments, channels) and this run's modules; ValueError naming the file,
    each step, field and value otherwise."""
    procedure = load_procedure(path)
    problems = check_procedure(procedure, station.dictionary)
    for i, step in enumerate(procedure.steps, start=1):
        module = getattr(step, "module", None)
        if module is not None and module not in modules:
            problems.append(f"step {i}: module = {module}: this run flies modules {modules}")
    if problems:
        raise ValueError(f"--procedure {str(path)!r}: " + "; ".join(problems))
    return procedure
