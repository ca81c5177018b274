"""The bench's CAN side under load, across processes (udp_multicast in a namespace).

Reference: a CAN bus carries one frame at a time; at 250 kbit/s a worst-case 8-byte
classic frame takes 135 bits = 540 µs (Davis et al. 2007), so a request + reply pair
needs 1.08 ms and no more than ~925 pairs fit in a second. A client that asks 1500 times
a second must see the replies spread over at least N × 1.08 ms, with the bench's bus
load never above 100 %, and (UDP on loopback, paced) not one frame lost.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim.bench.timing import classic_frame_bits
from tests.hil.harness import NetnsUnavailableError, bench_process, netns

N, RATE, BITRATE = 600, 1500.0, 250_000
BENCH = f"""
[bench]
poll_s = 0.001

[can.can0]
devices = ["wheel0"]
window_s = 0.1

[can.can0.bus]
interface = "udp_multicast"
channel = "239.74.0.2"
bitrate = {BITRATE}
options = {{ port = 43115 }}
"""


@pytest.mark.hil
@pytest.mark.timeout(60)
def test_bench_paces_can_at_its_bit_rate(tmp_path: Path) -> None:
    """Over-asked bus: replies take ≥ N × (request + reply frame time), load ≤ 100 %,
    every request answered."""
    cfg = tmp_path / "bench.toml"
    cfg.write_text(BENCH)
    client = str(Path(__file__).with_name("can_client.py"))
    try:
        with netns() as prefix, bench_process(cfg, tmp_path, prefix) as b:
            r = subprocess.run(
                [*prefix, sys.executable, client, "239.74.0.2", "43115", str(N), str(RATE)],
                capture_output=True, text=True, timeout=40,
            )  # fmt: skip
    except NetnsUnavailableError as error:
        pytest.skip(f"cross-process CAN needs a network namespace: {error}")
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout)
    can = b["truth"]["can"]["can0"]
    pair_s = 2 * classic_frame_bits(8) / BITRATE
    assert out["replies"] == N, out
    assert can["frames_to_devices"] == N and can["frames_from_devices"] == N
    assert out["t_last_reply"] - out["t0"] >= N * pair_s * 0.98  # 0.98: the last reply's
    # own frame may end after the client's clock read
    assert out["t_sent"] - out["t0"] < N * pair_s  # the client did ask faster than that
    assert can["bus_load_peak"] <= 1.0 + 1e-9
    assert can["bus_load"] > 0.0
    assert can["max_backlog_s"] > 0.1  # the replies queued behind each other
