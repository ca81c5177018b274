"""``bolas sim stress``: a guard stop is reported as ``stopped: cause``, counted apart from
``ok``, and fails the sweep unless the case was built to stop there."""

from __future__ import annotations

from sim.physics.stress import _case, verdict


def _row(case: str, status: str, expected: str) -> dict[str, object]:
    return {"case": case, "status": status, "expected": expected, "as_expected": status == expected}


def test_counts_and_verdict() -> None:
    rows = [
        _row("a", "ok", "ok"),
        _row("b", "stopped: penetration", "stopped: penetration"),
        _row("c", "refused", "ok"),
    ]
    v = verdict(rows)
    assert v["counts"] == {"ok": 1, "stopped": 1, "refused": 1}
    assert not v["ok"] and v["unexpected"] == ["c"]
    assert verdict(rows[:2])["ok"]


def test_real_guard_stop_is_not_ok() -> None:
    """Reference: the strain guard (DESIGN.md "Errors"). A tether whose break strain is
    1e-4 snaps taut at about 0.05 s (5 % slack closing at 2 m/s) and must stop there; the
    row says so and, expected to complete, fails the sweep (was counted as ok)."""
    over = {
        "horizon_s": 0.08,
        "tether": {"break_strain": 1e-4},
        "integrator": {"method": "symplectic_euler", "dt_s": 5e-6},
    }
    row = _case("snap breaks", "tether-snap", over)
    assert row["status"] == "stopped: strain"
    assert 0.03 < row["sim_s"] < 0.08
    v = verdict([row])
    assert v["counts"]["stopped"] == 1 and v["counts"]["ok"] == 0 and not v["ok"]
    assert verdict([_case("snap breaks", "tether-snap", over, expect="stopped: strain")])["ok"]
