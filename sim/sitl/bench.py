"""``bolas bench sitl``: the tether-free phases (latched, mapping, disposal) as a real-time
factor, ours and Basilisk's, measured in the same process one after the other.

Ours: ``SitlRun`` started latched — three flight instances (``fsw.flight.build_module``:
every app, the packet link) at 50 Hz, each over its real drivers and in-memory wires to
the device emulators, the rigid latched plant (RK4 at 10 ms), the ground station over the
radio-link emulator. Timed: the loop only (setup and numba warm-up excluded).

Basilisk (PyPI ``bsk``): three spacecraft (1.3 kg, 1U inertia), each with three reaction
wheels (``BCT_RWP015``) on the body axes, simple navigation, inertial-pointing guidance,
attitude tracking error and MRP feedback (C++ FSW modules) at 50 Hz, dynamics RK4 at
100 Hz (``svIntegratorRK4``, Basilisk's default). Timed: ``ExecuteSimulation`` only.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any


def ours(sim_s: float) -> dict[str, Any]:
    """Real-time factor of our SITL over ``sim_s`` simulated seconds, latched start."""
    from sim.sitl.config import SitlConfig
    from sim.sitl.runner import SitlRun

    run = SitlRun(SitlConfig(start="latched", max_s=sim_s, plots=False, mapping_s=sim_s / 2,
                             disposal_s=sim_s), None, progress=False)  # fmt: skip
    t0 = time.perf_counter()
    summary = run.run()
    wall = time.perf_counter() - t0
    return {
        "sim_s": summary["sim_s"],
        "wall_s": wall,
        "real_time_factor": summary["sim_s"] / wall,
        "frames": summary["frames"],
        "us_per_frame_all_3_modules": 1e6 * wall / max(summary["frames"], 1),
        "flight_software": summary["flight_software"],
        "phases_reached": sorted({p for ph in summary["phases"].values() for p in ph}),
    }


def basilisk(sim_s: float) -> dict[str, Any]:
    """Real-time factor of the comparable Basilisk loop (see the module docstring)."""
    import numpy as np
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback, rwMotorTorque
    from Basilisk.simulation import reactionWheelStateEffector, simpleNav, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros, simHelpers, simIncludeRW

    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("proc")
    proc.addTask(sim.CreateNewTask("dyn", macros.sec2nano(0.01)))
    proc.addTask(sim.CreateNewTask("fsw", macros.sec2nano(0.02)))
    keep: list[Any] = []
    inertia = [0.0022, 0, 0, 0, 0.0022, 0, 0, 0, 0.0022]
    for i in range(3):
        sc = spacecraft.Spacecraft()
        sc.ModelTag = f"module{i + 1}"
        sc.hub.mHub = 1.3
        sc.hub.IHubPntBc_B = simHelpers.np2EigenMatrix3d(inertia)
        sc.hub.sigma_BNInit = [[0.1 * (i + 1)], [0.2], [-0.3]]
        sc.hub.omega_BN_BInit = [[0.01], [-0.02], [0.015]]
        factory = simIncludeRW.rwFactory()
        for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1]):
            factory.create("BCT_RWP015", axis, Omega=0.0)
        rws = reactionWheelStateEffector.ReactionWheelStateEffector()
        rws.ModelTag = f"rw{i + 1}"
        factory.addToSpacecraft(sc.ModelTag, rws, sc)
        sim.AddModelToTask("dyn", rws, 2)
        sim.AddModelToTask("dyn", sc, 1)
        nav = simpleNav.SimpleNav()
        nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
        sim.AddModelToTask("dyn", nav)
        guide = inertial3D.inertial3D()
        guide.sigma_R0N = [0.0, 0.0, 0.0]
        err = attTrackingError.attTrackingError()
        err.attNavInMsg.subscribeTo(nav.attOutMsg)
        err.attRefInMsg.subscribeTo(guide.attRefOutMsg)
        ctrl = mrpFeedback.mrpFeedback()
        ctrl.guidInMsg.subscribeTo(err.attGuidOutMsg)
        veh = messaging.VehicleConfigMsgPayload()
        veh.ISCPntB_B = inertia
        veh_msg = messaging.VehicleConfigMsg().write(veh)
        ctrl.vehConfigInMsg.subscribeTo(veh_msg)
        rw_cfg = factory.getConfigMessage()
        ctrl.rwParamsInMsg.subscribeTo(rw_cfg)
        ctrl.rwSpeedsInMsg.subscribeTo(rws.rwSpeedOutMsg)
        ctrl.K, ctrl.Ki, ctrl.P = 0.0005, -1.0, 0.004
        alloc = rwMotorTorque.rwMotorTorque()
        alloc.controlAxes_B = [1, 0, 0, 0, 1, 0, 0, 0, 1]
        alloc.vehControlInMsg.subscribeTo(ctrl.cmdTorqueOutMsg)
        alloc.rwParamsInMsg.subscribeTo(rw_cfg)
        rws.rwMotorCmdInMsg.subscribeTo(alloc.rwMotorTorqueOutMsg)
        for prio, m in enumerate((guide, err, ctrl, alloc)):
            sim.AddModelToTask("fsw", m, 10 - prio)
        keep += [sc, rws, nav, guide, err, ctrl, alloc, veh_msg, rw_cfg, factory]
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(sim_s))
    t0 = time.perf_counter()
    sim.ExecuteSimulation()
    wall = time.perf_counter() - t0
    sigma = np.array(keep[0].scStateOutMsg.read().sigma_BN)
    return {
        "sim_s": sim_s,
        "wall_s": wall,
        "real_time_factor": sim_s / wall,
        "final_sigma_BN_module1": sigma.tolist(),
        "loop": "3 spacecraft × (3 RW, simpleNav, inertial3D, attTrackingError, mrpFeedback, "
        "rwMotorTorque) — C++ FSW at 50 Hz, RK4 dynamics at 100 Hz",
    }


def _load() -> float | None:
    """1-minute load average (the numbers are only comparable at similar load)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # not available on this platform
        return None


def run_bench(sim_s: float = 60.0, repeats: int = 1, basilisk: bool = True) -> dict[str, Any]:
    """Both, ``repeats`` times interleaved; the best of each is reported."""
    if not sim_s > 0 or repeats < 1:
        raise ValueError(f"--seconds {sim_s} / --repeats {repeats}: expected > 0 and >= 1")
    load_before = _load()
    ours(min(sim_s, 5.0))  # warm caches (numba, imports)
    rounds: list[dict[str, Any]] = []
    bsk_error = None
    for _ in range(repeats):
        row: dict[str, Any] = {"ours": ours(sim_s)}
        if basilisk and bsk_error is None:
            try:
                row["basilisk"] = globals()["basilisk"](sim_s)
            except Exception as error:
                bsk_error = f"{type(error).__name__}: {error}"
        rounds.append(row)
    best = max(rounds, key=lambda r: r["ours"]["real_time_factor"])
    out: dict[str, Any] = {
        "ours": best["ours"],
        "goal_real_time_factor": 100.0,
        "aim_real_time_factor": 300.0,
        "machine": f"{platform.machine()} {platform.python_implementation()} "
        f"{platform.python_version()}",
        "rounds": rounds,
        "load_avg_1m": {"before": load_before, "after": _load()},
    }
    bsk = [r["basilisk"] for r in rounds if "basilisk" in r]
    if bsk:
        b = max(bsk, key=lambda r: r["real_time_factor"])
        out["basilisk"] = b
        out["ours_over_basilisk"] = best["ours"]["real_time_factor"] / b["real_time_factor"]
    elif basilisk:
        out["basilisk"] = {"blocked": bsk_error or "not run"}
    return out
