"""Stress sweep (``bolas sim stress``): each case runs stably with bounded energy or stops
with a named cause — never a silent NaN.

Cases, each with the status it must end in (``verdict``): Young's modulus 1–200 GPa
(tether-snap), impact speed 1–50 m/s (capture-spin), node count 31–1201 (tether-snap),
and deep penetration (the study's soft K = 500 N/m^1.5
for tether nodes and for the modules). Tether-only cases use the tree-implicit Euler at
20 µs (its snap peaks stay within 1 % of the converged strain there; at 50 µs and above
the peak strain of a snap is overestimated); capture cases the IMEX symplectic Euler.
"""

from __future__ import annotations

from typing import Any

from sim.physics import run
from sim.physics.compile import StepLimitError, compile_scene
from sim.scenes import load_scene


def status_of(error: Any) -> str:
    """``ok`` for a run that reached its horizon, ``stopped: <cause>`` for a guard stop."""
    return "ok" if error is None else f"stopped: {error.cause}"


def _case(
    name: str, scene: str, overrides: dict[str, Any], expect: str = "ok", samples: int = 40
) -> dict[str, Any]:
    """One case; ``expect`` is the status it must end in (``ok`` or ``stopped: cause``)."""
    try:
        model, state = compile_scene(load_scene(scene, overrides))
    except StepLimitError as error:
        return {
            "case": name,
            "status": "refused",
            "expected": expect,
            "as_expected": expect == "refused",
            "message": str(error),
        }
    res = run.simulate(model, state, samples=samples, raise_on_guard=False)
    s = res.summary
    row = {
        "case": name,
        "scene": scene,
        "integrator": model.report.method_name,
        "dt_s": model.dt_s,
        "horizon_s": model.horizon_s,
        "sim_s": s["sim_s"],
        "wall_s": s["wall_s"],
        "status": status_of(res.error),
        "expected": expect,
        "as_expected": status_of(res.error) == expect,
        "energy_max_rel_growth": s["energy"]["max_rel_growth"],
        "max_strain": s["max_strain"],
        "max_penetration_m": s["max_penetration_m"],
    }
    if res.error is not None:
        row["message"] = str(res.error)
    return row


def stress(horizon_s: float = 60.0, capture_horizon_s: float | None = None) -> dict[str, Any]:
    """Run every case for ``horizon_s`` seconds (60 by default; capture cases for
    ``capture_horizon_s``, default the same); rows + an overall verdict."""
    cap_h = horizon_s if capture_horizon_s is None else capture_horizon_s
    be = {"method": "implicit_euler", "dt_s": 2e-5, "substep": True}
    rows = []
    for e_gpa in (1.0, 25.0, 200.0):
        rows.append(
            _case(
                f"E = {e_gpa:g} GPa",
                "tether-snap",
                {
                    "horizon_s": horizon_s,
                    "tether": {"youngs_modulus_pa": e_gpa * 1e9},
                    "integrator": be,
                },
            )
        )
    # expected outcomes (benchmarks/physics.md, stress): the 1201-node snap resolves a strain
    # peak above the break strain (0.132 > 0.12 at 2.05 s) and a 50 m/s impact breaks the
    # tether at 0.037 s — named physical stops; a NaN or energy stop is never expected
    for n_total, per_arm in ((31, 10), (121, 40), (1201, 400)):
        rows.append(
            _case(
                f"nodes = {n_total}",
                "tether-snap",
                {"horizon_s": horizon_s, "tether": {"nodes_per_arm": per_arm}, "integrator": be},
                expect="stopped: strain" if n_total == 1201 and horizon_s > 2.05 else "ok",
            )
        )
    for speed in (1.0, 15.0, 50.0):
        rows.append(
            _case(
                f"impact {speed:g} m/s",
                "capture-spin",
                {"horizon_s": cap_h, "initial": {"velocity_I_m_s": [0.0, speed, 0.0]}},
                expect="stopped: strain" if speed == 50.0 and cap_h > 0.037 else "ok",
            )
        )
    rows.append(
        _case(
            "deep penetration: tether nodes with K = 500",
            "capture-spin",
            {"horizon_s": cap_h, "contact": {"node_stiffness": 500.0}},
            expect="stopped: penetration" if cap_h > 0.084 else "ok",  # 5 cm at 0.084 s
        )
    )
    rows.append(
        _case(
            "deep penetration: modules with K = 500 (SPEC: ~0.9 m at 15 m/s)",
            "capture-still",
            {
                "horizon_s": cap_h,
                "contact": {"module_stiffness": 500.0, "max_penetration_m": 0.3},
                "forces": {"grippers": False},  # a latch would hold the corner at first touch
                "initial": {"hub_position_I_m": [1.775, -3.0, 1.025]},  # module 2 aimed at the face
            },
        )  # completes: the corner sinks 88 mm, below the 0.3 m bound (physics.md)
    )
    return verdict(rows) | {"horizon_s": horizon_s, "capture_horizon_s": cap_h}


def verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts of ``ok`` / ``stopped`` / ``refused`` rows and the goal: every case ends as
    it is expected to (a stable case reaches its horizon with bounded energy; a case built
    to exceed a physical bound stops on that guard). ``ok`` False → ``bolas`` exits 1."""
    counts = {"ok": 0, "stopped": 0, "refused": 0}
    for r in rows:
        counts[r["status"].split(":")[0]] += 1
    unexpected = [r["case"] for r in rows if not r["as_expected"]]
    return {
        "rows": rows,
        "counts": counts,
        "unexpected": unexpected,
        "ok": not unexpected,
        "note": "a guard stop (status 'stopped: cause') is counted apart from 'ok'; the "
        "sweep passes only when every case ends with its expected status",
    }
