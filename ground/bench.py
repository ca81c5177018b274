"""``bolas bench ground``: costs of the packet layer and the archive, and link capacity.

Each figure is the median of ``repeats`` timed batches (``time.perf_counter``); the
peer figures (bare ``spacepackets`` unpack, bare HMAC) are timed in the same run so
ratios compare like with like on a loaded machine.
"""

from __future__ import annotations

import hashlib
import hmac
import statistics
import time
from collections.abc import Callable
from typing import Any


def _median_us(fn: Callable[[], Any], n: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(times)


def run(n: int = 2000, repeats: int = 5, channels: int = 20) -> dict[str, Any]:
    from spacepackets.ecss.tm import PusTm

    from drivers.ccsds import pus
    from drivers.ccsds.auth import TelecommandAcceptor
    from drivers.ccsds.framing import KissDeframer, encode_frame
    from drivers.ccsds.packets import build_tc, build_tm, parse_tm
    from drivers.ccsds.source import TelemetrySource
    from ground.archive import Archive
    from ground.dictionary import Dictionary
    from ground.station import GroundStation

    key = bytes(range(32))
    payload = pus.encode_function(513, [("f64", 0.5), ("i64", 2)])
    seq = iter(range(1, 10**9))
    tc_us = _median_us(
        lambda: build_tc(1, 0, 8, 1, payload, key=key, spi=1, sequence_number=next(seq)), n, repeats
    )
    acceptor = TelecommandAcceptor(1, key, window=64)
    frames = [
        build_tc(1, 0, 8, 1, payload, key=key, spi=1, sequence_number=s)
        for s in range(1, n * repeats + 1)
    ]
    it = iter(frames)
    accept_us = _median_us(lambda: acceptor.accept(next(it), 0.0), n, repeats)
    signed = frames[0][:-18]
    hmac_us = _median_us(lambda: hmac.new(key, signed, hashlib.sha256).digest(), n, repeats)

    values = [("f64", 1.0 + i) for i in range(channels)]
    hk = pus.encode_structure(3, 2**channels - 1, values)
    tm = build_tm(1, 0, 3, 25, 12.5, hk)
    tm_build_us = _median_us(lambda: build_tm(1, 0, 3, 25, 12.5, hk), n, repeats)
    parse_us = _median_us(lambda: pus.decode_tm_payload(parse_tm(tm)), n, repeats)
    bare_us = _median_us(lambda: PusTm.unpack(tm, timestamp_len=7), n, repeats)
    frame = encode_frame(tm)
    deframe_us = _median_us(lambda: list(KissDeframer().feed(frame)), n, repeats)

    dictionary = Dictionary.from_data(
        {"telemetry": [{"name": f"c.x{i}", "id": 768 + i, "type": "f64"} for i in range(channels)]}
    )
    station = GroundStation(dictionary, {}, Archive())
    src = TelemetrySource(1)
    stream = [encode_frame(src.structure(float(i), 3, 2**channels - 1, values)) for i in range(n)]
    t0 = time.perf_counter()
    for i, f in enumerate(stream):
        station.receive(1, float(i), f)
    ingest_s = time.perf_counter() - t0
    assert station.archive.count("packets") == n

    airtime_s = len(frame) * 8 / 9600
    return {
        "tc_build_us": tc_us,
        "tc_accept_us": accept_us,
        "hmac_sha256_us": hmac_us,
        "tm_build_us": tm_build_us,
        "tm_parse_decode_us": parse_us,
        "spacepackets_unpack_us": bare_us,
        "ratio_parse_vs_bare_unpack": parse_us / bare_us,
        "kiss_deframe_us": deframe_us,
        "archive_ingest_packets_per_s": n / ingest_s,
        "hk_channels": channels,
        "hk_frame_bytes": len(frame),
        "tc_frame_bytes": len(encode_frame(frames[0])),
        "hk_airtime_s_at_9600": airtime_s,
        "max_hk_rate_hz_at_9600": 1.0 / airtime_s,
        "n": n,
        "repeats": repeats,
    }
