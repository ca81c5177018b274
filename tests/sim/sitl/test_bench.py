"""``bolas bench sitl`` (``sim.sitl.bench.run_bench``): what it times and how it refuses.

Reference: the SITL frame rate (50 Hz base frame, SPEC/DESIGN): ``sim_s`` simulated
seconds are ``50 * sim_s`` frames; the real-time factor is simulated over wall time.
"""

import math

import pytest

from sim.sitl.bench import run_bench


def test_short_bench_counts_frames_and_reports_the_load() -> None:
    out = run_bench(sim_s=0.4, repeats=1, basilisk=False)
    ours = out["ours"]
    assert ours["frames"] == 20 and math.isclose(ours["sim_s"], 0.4, rel_tol=1e-9)
    assert math.isclose(ours["real_time_factor"], ours["sim_s"] / ours["wall_s"])
    assert "basilisk" not in out and len(out["rounds"]) == 1
    assert set(out["load_avg_1m"]) == {"before", "after"}


@pytest.mark.parametrize(("sim_s", "repeats"), [(0.0, 1), (-1.0, 1), (1.0, 0), (math.nan, 1)])
def test_bad_arguments_are_refused(sim_s: float, repeats: int) -> None:
    with pytest.raises(ValueError, match="--seconds"):
        run_bench(sim_s=sim_s, repeats=repeats, basilisk=False)
