"""Independent tools decode what a SITL run puts on the air and on the CAN bus.

One short SITL run (three modules latched, 20 s), with every module's radio beacon on
(``RadioPacketLink.set_beacon``, what disposal calls) so that beacon packets are mixed
into the downlink: ccsdspy (NASA's CCSDS packet decoder, independent of this project)
splits each module's raw downlink into packets without losing sync, and cantools (with
nothing but the DBC files) decodes every frame seen on every module's CAN bus.
"""

from __future__ import annotations

import io
from typing import Any

import cantools
import numpy as np
import pytest

from drivers.can.codec import DBC_PATH
from drivers.ccsds.beacon import BEACON_APID_BASE
from sim.sitl.config import SitlConfig
from sim.sitl.runner import SitlRun

pytestmark = pytest.mark.timeout(900)


@pytest.fixture(scope="module")
def captured() -> dict[str, Any]:
    cfg = SitlConfig(scene="capture-still", start="latched", max_s=20.0, plots=False)
    run = SitlRun(cfg, None, progress=False)
    packets: dict[int, list[bytes]] = {m: [] for m in run.ids}
    frames: list[tuple[int, bytes]] = []
    on_air = run.ground.on_air

    def tap_air(module: int, t_s: float, packet: bytes) -> None:
        packets[module].append(bytes(packet))
        on_air(module, t_s, packet)

    run.ground.on_air = tap_air  # type: ignore[method-assign]
    for rig in run.rigs:
        broadcast = rig.hub.broadcast

        def tap_can(sender: Any, frame: Any, broadcast: Any = broadcast) -> None:
            frames.append((frame.arbitration_id, bytes(frame.data)))
            broadcast(sender, frame)

        rig.hub.broadcast = tap_can  # type: ignore[method-assign]
    for handle in run.modules:
        text = f"BOLAS m{handle.module_id} TEST".encode()
        assert handle.obj.link.set_beacon(True, 2.0, text).ok
    summary = run.run()
    statuses = dict(run.ground.archive.db.execute("SELECT status, COUNT(*) FROM frames GROUP BY 1"))
    return {"packets": packets, "frames": frames, "summary": summary, "statuses": statuses}


def test_ccsdspy_splits_every_downlink_without_losing_sync(captured: dict[str, Any]) -> None:
    """ccsdspy's packet splitter walks each module's raw stream by the primary headers'
    length fields: it yields exactly the packets sent, byte for byte (one lost sync would
    merge or cut packets), beacons among them on their own APID."""
    from ccsdspy.utils import split_packet_bytes

    beacons = 0
    for module, sent in captured["packets"].items():
        assert len(sent) > 50
        stream = b"".join(sent)
        split = split_packet_bytes(io.BytesIO(stream))
        assert [bytes(p) for p in split] == sent
        apids = {((p[0] << 8) | p[1]) & 0x7FF for p in sent}
        assert apids == {module, BEACON_APID_BASE + module}
        beacons += sum(((p[0] << 8) | p[1]) & 0x7FF == BEACON_APID_BASE + module for p in sent)
    assert beacons >= 3 * 5


def test_ccsdspy_decodes_the_beacons_with_a_packet_definition(captured: dict[str, Any]) -> None:
    """A ccsdspy packet definition of the beacon layout (u8 length, text) reads every
    beacon of module 1's stream, filtered out of the mixed stream by APID."""
    import ccsdspy
    from ccsdspy import PacketArray, PacketField
    from ccsdspy.utils import split_by_apid

    streams = split_by_apid(io.BytesIO(b"".join(captured["packets"][1])))
    beacon = streams[BEACON_APID_BASE + 1]
    text = b"BOLAS m1 TEST"
    pkt = ccsdspy.FixedLength(
        [
            PacketField(name="LENGTH", data_type="uint", bit_length=8),
            PacketArray(name="TEXT", data_type="uint", bit_length=8, array_shape=len(text)),
        ]
    )
    out = pkt.load(beacon, include_primary_header=True)
    assert len(out["LENGTH"]) >= 5 and set(out["LENGTH"]) == {len(text)}
    assert all(bytes(np.asarray(row, dtype=np.uint8)) == text for row in out["TEXT"])
    assert set(out["CCSDS_SECONDARY_FLAG"]) == {0}


def test_the_archive_files_no_beacon_as_an_error(captured: dict[str, Any]) -> None:
    assert set(captured["statuses"]) == {"ok"}


def test_cantools_decodes_every_frame_on_the_bus(captured: dict[str, Any]) -> None:
    """cantools with the two DBC files alone: 100 % of the frames decode (every node
    instance, the three wheels included), every identifier seen is a DBC message."""
    db = cantools.database.load_file(str(DBC_PATH))
    db.add_dbc_file(str(DBC_PATH.with_name("payload.dbc")))
    frames = captured["frames"]
    assert len(frames) > 1000
    decoded = 0
    for frame_id, data in frames:
        db.decode_message(frame_id, data)
        decoded += 1
    assert decoded == len(frames)
    assert {0x100, 0x101, 0x102, 0x110, 0x111, 0x112} <= {i for i, _ in frames}
