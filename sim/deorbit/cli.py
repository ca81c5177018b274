"""Commands ``bolas deorbit …`` and ``bolas budget …`` (and ``bolas bench deorbit``).

Handlers import the analysis modules lazily and return JSON-able dicts; bad input raises
``ValueError`` naming the field and value (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

_MODELS = ("exponential", "msis")
_ACTIVITIES = ("low", "moderate", "high")


def _add_atmosphere(p: argparse.ArgumentParser) -> None:
    p.add_argument("--atmosphere", choices=_MODELS, default="exponential", help="density model")
    p.add_argument(
        "--activity", choices=_ACTIVITIES, default="moderate", help="solar-activity preset"
    )


def _lifetime(args: argparse.Namespace) -> dict[str, Any]:
    from sim.deorbit.report import lifetime_report

    return lifetime_report(
        args.mass,
        args.area,
        args.cd,
        args.altitude,
        args.atmosphere,
        args.activity,
        tether_length_m=args.tether_length,
        tether_current_a=args.tether_current,
        inclination_deg=args.inclination,
    )


def _required_bc(args: argparse.Namespace) -> dict[str, Any]:
    from sim.deorbit.report import required_bc_report

    return required_bc_report(
        args.altitude, args.years, args.atmosphere, args.activity, args.mass, args.cd
    )


def _compare(args: argparse.Namespace) -> dict[str, Any]:
    from sim.deorbit.report import compare_plot, compare_table

    result = compare_table(args.atmosphere)
    result["plot"] = str(compare_plot(args.atmosphere, Path(args.out)))
    return result


def _bench(args: argparse.Namespace) -> dict[str, Any]:
    import json

    from sim.deorbit.report import bench

    result = bench(quick=args.quick)
    if getattr(args, "out", None):
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "deorbit_bench.json").write_text(json.dumps(result, indent=2, default=str))
    return result


def _budget_dv(args: argparse.Namespace) -> dict[str, Any]:
    from sim.deorbit.budget import (
        burn_time_s,
        delta_v_m_s,
        mass_flow_kg_s,
        plan_manoeuvres,
    )

    dv = delta_v_m_s(args.m0, args.mf, args.isp)
    out: dict[str, Any] = {
        "delta_v_m_s": dv,
        "m0_kg": args.m0,
        "mf_kg": args.mf,
        "propellant_kg": args.m0 - args.mf,
        "isp_s": args.isp,
        "thrust_n": args.thrust,
        "mass_flow_kg_s": mass_flow_kg_s(args.thrust, args.isp),
        "burn_time_full_s": burn_time_s(dv, args.m0, args.isp, args.thrust),
        "formula": "dv = g0 * Isp * ln(m0/mf), g0 = 9.80665 m/s^2",
    }
    if args.plan:
        try:
            dvs = [float(x) for x in args.plan.split(",") if x.strip()]
        except ValueError:
            raise ValueError(
                f"--plan must be comma-separated delta-v values in m/s, got {args.plan!r}"
            ) from None
        steps = plan_manoeuvres(dvs, args.m0, args.mf, args.isp, args.thrust)
        out["plan"] = [
            {
                "delta_v_m_s": s.delta_v_m_s,
                "propellant_kg": s.propellant_kg,
                "burn_time_s": s.burn_time_s,
                "mass_after_kg": s.mass_after_kg,
                "propellant_left_kg": s.propellant_left_kg,
                "feasible": s.feasible,
            }
            for s in steps
        ]
        out["ok"] = all(s.feasible for s in steps)
        out["propellant_left_kg"] = steps[-1].propellant_left_kg if steps else args.m0 - args.mf
    return out


def register(top: Any, bench: Any) -> None:
    """Register the ``deorbit`` and ``budget`` groups and the ``deorbit`` benchmark."""
    group = top.add_parser("deorbit", help="de-orbit analysis: lifetime, sizing, benchmarks")
    sub = group.add_subparsers(dest="deorbit_command", metavar="COMMAND")

    p = sub.add_parser("lifetime", help="orbit-averaged lifetime of a circular orbit")
    p.add_argument("--mass", type=float, required=True, help="mass (kg)")
    p.add_argument("--area", type=float, required=True, help="drag area (m^2)")
    p.add_argument("--cd", type=float, required=True, help="drag coefficient")
    p.add_argument("--altitude", type=float, required=True, help="initial altitude (km)")
    _add_atmosphere(p)
    p.add_argument("--tether-length", type=float, default=None, help="EDT length (m), optional")
    p.add_argument("--tether-current", type=float, default=None, help="EDT mean current (A)")
    p.add_argument("--inclination", type=float, default=0.0, help="inclination (deg), for EDT")
    p.set_defaults(handler=_lifetime)

    p = sub.add_parser("required-bc", help="ballistic coefficient to re-enter within N years")
    p.add_argument("--altitude", type=float, required=True, help="initial altitude (km)")
    p.add_argument("--years", type=float, required=True, help="allowed lifetime (years)")
    p.add_argument("--mass", type=float, default=None, help="mass (kg), for the required area")
    p.add_argument("--cd", type=float, default=None, help="drag coefficient, for the area")
    _add_atmosphere(p)
    p.set_defaults(handler=_required_bc)

    p = sub.add_parser("compare", help="lifetime vs altitude, SPEC §4 configurations (+PNG)")
    p.add_argument("--atmosphere", choices=_MODELS, default="exponential", help="density model")
    p.add_argument("--out", default="deorbit-out", help="folder for the PNG plot")
    p.set_defaults(handler=_compare)

    for parent in (sub, bench):
        p = parent.add_parser(
            "deorbit" if parent is bench else "bench", help="averaged vs numerical"
        )
        p.add_argument("--quick", action="store_true", help="skip the tightest tolerance")
        p.add_argument("--out", default=None, help="folder for deorbit_bench.json")
        p.set_defaults(handler=_bench)

    group = top.add_parser("budget", help="propulsion budget (Tsiolkovsky)")
    sub = group.add_subparsers(dest="budget_command", metavar="COMMAND")
    p = sub.add_parser("dv", help="delta-v, burn time, propellant after a manoeuvre plan")
    p.add_argument("--m0", type=float, default=1.3, help="initial mass (kg), SPEC §2: 1.3")
    p.add_argument("--mf", type=float, default=1.24, help="final (dry) mass (kg), SPEC §2: 1.24")
    p.add_argument("--isp", type=float, default=0.6, help="specific impulse (s), study: 0.6")
    p.add_argument("--thrust", type=float, default=0.5, help="thrust (N), 4 nozzles: 0.5")
    p.add_argument("--plan", default=None, help="comma-separated manoeuvre delta-v's (m/s)")
    p.set_defaults(handler=_budget_dv)
