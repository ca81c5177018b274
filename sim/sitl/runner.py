"""The SITL loop: three flight instances, the plant, the emulators and the ground, in
lock-step at the flight base frame (50 Hz).

One frame k (t = k / frame_hz):

1. uplink packets that reached each module's antenna are handed to its radio emulator;
2. each live module advances its own ``SimulatedClock`` to t and runs one frame (its apps
   talk to the emulators through the real drivers over in-memory wires; what its radio
   transmits goes onto its downlink at t);
3. the emulators set the actuator outputs for [t, t + dt) (``rig.prepare``), the plant
   steps dt (sub-stepping at its own step), the emulators catch up (``rig.advance``);
4. the ground archives what has reached it by t + dt and advances its procedure.

Everything is driven by simulated time and seeded generators, so a run is a function of
(configuration, seed): same inputs → identical telemetry, bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sim.devices.base import Emulator
from sim.devices.faults import FaultConfig, FaultInjector
from sim.devices.rig import InMemoryRig
from sim.devices.wheel import WheelBank
from sim.physics.compile import compile_scene
from sim.progress import Progress
from sim.scenes.loader import load_scene, scene_sha256
from sim.sitl.attack import ATTACK_KINDS, CrosslinkAttacker
from sim.sitl.config import SitlConfig
from sim.sitl.flight import FlightHandle, make_module
from sim.sitl.groundlink import GroundSegment, sitl_key
from sim.sitl.payload import GripperEmulator
from sim.sitl.plant import LATCHED, TETHERED, PlantParams, SitlPlant
from sim.sitl.rigid import Body, RigidAssembly

DISPOSAL, SAFE = "DISPOSAL", "SAFE"
log = logging.getLogger("bolas.sitl")


def start_latched(plant: SitlPlant) -> None:
    """Put every module latched on a face of the target, camera (+z of B) facing it.

    Module k goes on the face whose outward normal is nearest its arm's direction in the
    scene (arms at 90°, 210°, 330° from +x toward +z), centred, its body ``size/2`` off the
    face. The assembly starts with the target's motion (velocity, spin); wheels at rest.
    No tether: a latched start has none in the model (its 6.6 g is left out; logged).
    """
    m, st = plant.model, plant.state
    N, M = m.n_nodes, m.n_modules
    s = float(m.box_B[:, 0].max() * 2.0)
    R_IT = Rotation.from_quat(st.tq)
    mods = []
    for k in range(M):
        th = math.radians(90.0 + 360.0 * k / M)
        e = np.array([math.cos(th), 0.0, math.sin(th)])
        f = int(np.argmax(m.normals @ R_IT.inv().apply(e)))
        n, d = m.normals[f], float(m.offsets[f])
        z = -n
        x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        R_TB = np.column_stack([x, np.cross(z, x), z])
        mods.append(Body(float(m.mass[N + k]), m.inertia_B[k].copy(), n * (d + s / 2.0),
                         Rotation.from_matrix(R_TB).as_quat()))  # fmt: skip
    target = Body(m.target_mass, m.target_inertia.copy(), np.zeros(3), np.array([0, 0, 0, 1.0]))
    w_T = R_IT.inv().apply(st.tL) / m.target_inertia
    rg = RigidAssembly(target, mods, np.zeros((0, 4)), st.tq, st.tr, st.tv, np.zeros(3),
                       np.zeros((M, 3)))  # fmt: skip
    rg.H = R_IT.apply(rg.J_T @ w_T)
    plant.set_rigid(rg, np.array([b.p_T for b in mods]))
    plant.latched_at = [0.0] * M
    plant.switches.append({
        "t_s": 0.0, "model": LATCHED,
        "what": f"latched start: {M} modules on target faces, no tether (6.6 g left out), "
                f"rigid body {rg.mass:.2f} kg, RK4 at dt = {plant.p.rigid_dt_s:g} s",
    })  # fmt: skip


class SitlRun:
    """One SITL run (``run()`` returns the summary; outputs go to ``out`` when given)."""

    def __init__(self, config: SitlConfig, out: Path | None = None, progress: bool = True):
        self.cfg = config
        self.out = out
        self.progress = progress
        self.bar: Progress | None = None
        if progress:
            self.bar = Progress(config.max_s, "sim s", "sitl", every_s=config.progress_every_s)
        self.wall0 = time.perf_counter()
        scene = load_scene(config.scene, {"seed": config.seed})
        model, state = compile_scene(scene)
        self.scene = scene
        coast = config.coast_s if config.start == "deploy" else 0.0
        self.plant = SitlPlant(
            model, state, PlantParams(altitude_m=scene.atmosphere.altitude_m), coast_s=coast
        )
        if config.start == "latched":
            start_latched(self.plant)
        self.dt = 1.0 / config.frame_hz
        M = model.n_modules
        if M != 3:
            raise ValueError(f"scene {config.scene!r}: tether.arms = {M}; the SITL flies 3")
        self.ids = [1, 2, 3]
        dev_faults: dict[int, dict[str, FaultConfig]] = {k: {} for k in self.ids}
        for f in config.faults:
            if f.kind == "nozzle-dead" and f.module is not None:
                dev_faults[f.module]["nozzle"] = FaultConfig(dead=True)
        # the gripper on every module; the load pin only with a tether (a latched start
        # has none in the model)
        optional = ("gripper", "tether") if config.start == "deploy" else ("gripper",)
        self.rigs = [InMemoryRig(self.plant.view(k), dev_faults[k + 1], optional)
                     for k in range(M)]  # fmt: skip
        for k, rig in enumerate(self.rigs):  # sensor noise streams from the run's seed
            imu_ss, vis_ss = np.random.SeedSequence([config.seed, k + 1]).spawn(2)
            rig.imu.rng = np.random.default_rng(imu_ss)
            rig.vision.rng = np.random.default_rng(vis_ss)
        self.flight_params = self._flight_params()
        self.alive = [True] * M
        # emulators whose outputs feed the plant every step advance every frame; the
        # others (battery, valve, sensors, radio: exact or lazy over any interval, and
        # brought up to date before every request by their endpoints) once a second
        self.slow_every = max(1, round(config.frame_hz))
        self._fast = {id(r): [*r.wheels, r.nozzle, r.magnetorquer, r.gripper] for r in self.rigs}
        # only emulators that override ``prepare`` (the nozzle chip) have work in it
        self._prepare = [e for r in self.rigs for e in r.emulators
                         if type(e).prepare is not Emulator.prepare]  # fmt: skip
        # per frame, in rig order; an emulator that overrides neither ``step`` nor
        # ``advance`` (the magnetorquer: it only answers requests) has nothing to advance
        # (the three wheels of a rig as one ``WheelBank``: the same work, fewer calls)
        self._fast_lists = [
            [WheelBank(r.wheels), *(e for e in self._fast[id(r)][3:]
             if type(e).step is not Emulator.step or type(e).advance is not Emulator.advance)]
            for r in self.rigs
        ]  # fmt: skip
        # latched, a gripper's step does nothing (``try_latch`` returns at once for a
        # latched plant and the step keeps no state of its own): the per-frame lists
        # without them (they still advance with the slow set and before each request)
        self._fast_lists_latched = [
            [e for e in fast if type(e) is not GripperEmulator] for fast in self._fast_lists
        ]
        self._fast_flat = [e for fast in self._fast_lists for e in fast]
        self._fast_flat_latched = [e for fast in self._fast_lists_latched for e in fast]
        self._stuck_open: list[int] = []  # modules with the nozzle-stuck-open fault
        # the ground archives at 10 Hz (each frame keeps its own arrival time)
        self.ground_every = max(1, round(config.frame_hz / 10.0))
        self.modules: list[FlightHandle] = []
        for k, rig in enumerate(self.rigs):
            mid = k + 1
            self.modules.append(make_module(
                mid, rig, sitl_key(config.seed, mid), self.flight_params,
                use_flight=config.flight == "auto", apps=scene.flight.apps,
                swarm_key=sitl_key(config.seed, 0),
            ))  # fmt: skip
        outages = [(f.t_s, float(f.until_s)) for f in config.faults
                   if f.kind == "radio-outage" and f.until_s is not None]  # fmt: skip
        archive = ":memory:" if out is None else str(out / "telemetry.sqlite")
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / "telemetry.sqlite").unlink(missing_ok=True)
        self.ground = GroundSegment(self.modules[0].core.dictionary(), self.ids, archive,
                                    config.seed, outages, config.procedure)  # fmt: skip
        #: the crosslink attacker of the crosslink-* faults (None: no attack in this run)
        self.attacker = (
            CrosslinkAttacker() if any(f.kind in ATTACK_KINDS for f in config.faults) else None
        )
        for k, rig in enumerate(self.rigs):
            rig.radio.on_air_tx = self._make_tx(k + 1)
        self._set_live()
        self.phases: dict[int, dict[str, float]] = {m: {} for m in self.ids}
        self.mode_log: list[dict[str, Any]] = []
        for h in self.modules:
            self.phases[h.module_id][h.mode] = 0.0
            h.core.modes.on_change(self._make_mode_listener(h.module_id))
        self.pending_faults = sorted(config.faults, key=lambda f: f.t_s)
        self.fault_log: list[dict[str, Any]] = []
        keys = ("t", "soc", "pressure", "dv", "wheel", "rate", "tension", "tension_peak",
                "mode", "coverage")  # fmt: skip
        self.records: dict[str, list[Any]] = {k: [] for k in keys}
        self.capture_frames: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
        #: tethered frames: [t_s, tension arm 1..3 N, peak N, strain, penetration m]
        self.capture_series: list[list[float]] = []
        self._acc_arm = np.zeros(3)
        self._acc_peak = 0.0
        self.tlm_hash = hashlib.sha256()
        self.t = 0.0
        self.frame = 0
        self.end_reason = ""
        self.log: list[str] = []

    def _flight_params(self) -> dict[str, Any]:
        """Flight parameters the SITL sets on every module: the mapping time and the
        drag device's verification pressure (``inflated_fraction`` of the sublimate's
        vapour pressure, what the inflatable model can reach); with ``start = latched``
        the skipped separation; then the user's ``flight_params``. No capture or ADCS
        threshold is overridden: the flight defaults fly the scene."""
        from sim.devices.models.inflatable import InflatableParams

        ip = InflatableParams()
        p_ok = self.cfg.inflated_fraction * ip.sublimate.vapour_pressure_pa(ip.temperature_k)
        params: dict[str, Any] = {
            "capture.MAPPING_MAX_S": self.cfg.mapping_s,
            "disposal.MIN_PRESSURE_PA": p_ok,
        }
        if self.cfg.start == "latched":
            # the latched start has no tether in the model (nothing to spread and tension,
            # no load pin): SEPARATION is a phase the scenario skipped, not one to wait for
            params["capture.SEPARATION_MAX_S"] = 0.0
        return {**params, **self.scene.flight.params, **self.cfg.flight_params}

    # ------------------------------------------------------------------ hooks
    def _make_tx(self, mid: int):
        """Over the air: the ground downlink and every other live module (crosslink)."""

        attacker = self.attacker

        def tx(packet: bytes, power_dbm: float) -> None:
            if not self.alive[mid - 1]:
                return
            if attacker is not None:
                attacker.listen(mid, packet)
            self.ground.on_air(mid, self.t, packet)
            for k, rig in enumerate(self.rigs):
                if k != mid - 1 and self.alive[k]:
                    rig.radio.deliver(packet)

        return tx

    def _make_mode_listener(self, mid: int):
        def changed(old: Any, new: Any) -> None:
            name = str(getattr(new, "value", new))
            self.phases[mid].setdefault(name, round(self.t, 6))
            self.mode_log.append(
                {
                    "t_s": round(self.t, 6),
                    "module": mid,
                    "from": str(getattr(old, "value", old)),
                    "to": name,
                }
            )
            self._say(f"t = {self.t:9.2f} s  module {mid}: {getattr(old, 'value', old)} → {name}")

        return changed

    def _say(self, line: str) -> None:
        self.log.append(line)
        if self.bar is not None:
            self.bar.message(line)
        else:
            log.info(line)

    def _expected_end_s(self) -> float:
        """The run's end as now expected (for the ETA): hand-over + capture timeout, then
        the mapping and the disposal watch, from the phases reached so far; max_s caps it."""
        cfg, entered = self.cfg, list(self.phases.values())
        disposal = [p[DISPOSAL] for p in entered if DISPOSAL in p]
        mapping = [p["MAPPING"] for p in entered if "MAPPING" in p]
        if disposal:
            end = max(disposal) + cfg.disposal_s
        elif mapping:
            end = max(mapping) + cfg.mapping_s + cfg.disposal_s
        else:
            end = max(self.t, cfg.coast_s) + cfg.capture_timeout_s + cfg.mapping_s
            end += cfg.disposal_s
        return float(min(cfg.max_s, max(end, self.t)))

    def _set_live(self) -> None:
        """The live modules' handles (and with their radios), in module order; called
        whenever ``alive`` changes (only ``_apply_faults`` changes it)."""
        self._live = [h for k, h in enumerate(self.modules) if self.alive[k]]
        self._live_radios = [(h, self.rigs[k].radio) for k, h in enumerate(self.modules)
                             if self.alive[k]]  # fmt: skip

    # ------------------------------------------------------------------ faults
    def _apply_faults(self) -> None:
        while self.pending_faults and self.pending_faults[0].t_s <= self.t + 1e-12:
            f = self.pending_faults.pop(0)
            k = (f.module or 1) - 1
            rig = self.rigs[k]
            if f.kind == "lose-module":
                self.alive[k] = False
                self._set_live()
                self.plant.lost.add(k)
                u = self.plant.inputs[k]
                u.nozzle_thrust[:] = 0.0
                u.mass_flow_kg_s = 0.0
                u.dipole_B[:] = 0.0
                for w in rig.wheels:
                    w.ctrl.mode = 0
                for ep in rig.endpoints.values():
                    ep.faults = FaultInjector(FaultConfig(dead=True))
            elif f.kind == "wheel-stuck":
                self.plant.inputs[k].stuck_axes.add(f.axis)
                self.plant.inputs[k].wheel_torque[f.axis] = 0.0
                ep = rig.can_endpoints[f"wheel{f.axis}"]
                ep.faults = FaultInjector(FaultConfig(stuck={"Speed": None}))
            elif f.kind == "nozzle-stuck-open":
                rig.nozzle.advance()
                rig.nozzle.model.fire(self.t, 0b1111, 6.5)
                self.plant.inputs[k].stuck_open = True
                if k not in self._stuck_open:
                    self._stuck_open.append(k)
            elif f.kind == "tether-break":
                self.plant.cut_tether(k)
            elif f.kind == "tether-slack":
                self.plant.pin_fraction[k] = 0.05
            elif f.kind == "tether-snag":
                self.plant.pin_extra_n[k] = 950.0
            elif f.kind in ATTACK_KINDS and self.attacker is not None:
                for packet in self.attacker.frames(f.kind, self.t):
                    for j, other in enumerate(self.rigs):
                        if self.alive[j]:
                            other.radio.deliver(packet)
            elif f.kind == "battery-cell":
                bm = rig.battery.model
                bm.p = bm.p.model_copy(update={"cells_series": max(1, bm.p.cells_series - 1)})
                bm.capacity_j *= 0.5
                bm.energy_j *= 0.5
            self.fault_log.append({"t_s": round(self.t, 6), "fault": f.label()})
            self._say(f"t = {self.t:9.2f} s  fault injected: {f.label()}")

    # ------------------------------------------------------------------ loop
    def _frame(self) -> None:
        t = self.t
        uplink = self.ground.uplink_packets
        for h, radio in self._live_radios:  # the live modules in order, with their radios
            pkts = uplink(h.module_id, t)
            if pkts:
                for pkt in pkts:
                    radio.deliver(pkt)
            h.run_frame()
        if self._stuck_open:
            self._keep_stuck_open()
        dt = self.dt
        for e in self._prepare:
            e.prepare(dt)
        plant = self.plant
        plant.step_frame(dt)
        frame = self.frame = self.frame + 1
        self.t = frame * dt
        if frame % self.slow_every == 0:
            for rig in self.rigs:
                for e in rig.emulators:
                    e.advance()
        else:  # the per-frame lists, flat (rig after rig, as listed)
            latched = plant.rigid is not None and plant.coast is None
            for e in self._fast_flat_latched if latched else self._fast_flat:
                e.advance()
        if frame % self.ground_every == 0:
            self.ground.step(self.t)

    def _keep_stuck_open(self) -> None:
        for k in self._stuck_open:
            if self.plant.inputs[k].stuck_open:
                model = self.rigs[k].nozzle.model
                if model.propellant_kg > 0.0 and not model.open_mask(self.t):
                    model.fire(self.t, 0b1111, 6.5)

    def _inflated(self, k: int) -> bool:
        src = self.rigs[k].valve.model.p.sublimate.vapour_pressure_pa(
            self.rigs[k].valve.model.p.temperature_k
        )
        return self.plant.inputs[k].inflation_pa >= self.cfg.inflated_fraction * src

    def _record(self) -> None:
        r = self.records
        r["t"].append(self.t)
        r["soc"].append([rig.battery.model.soc for rig in self.rigs])
        r["pressure"].append([u.inflation_pa for u in self.plant.inputs])
        r["dv"].append(self.plant.delta_v_mps.tolist())
        r["wheel"].append([self.plant.wheel_momentum(k).tolist() for k in range(3)])
        r["rate"].append([float(np.linalg.norm(self.plant.module_w_B(k))) for k in range(3)])
        self._take_peaks()
        r["tension"].append(self._acc_arm.tolist())
        r["tension_peak"].append(self._acc_peak)
        self._acc_arm = np.zeros(3)
        self._acc_peak = 0.0
        r["mode"].append([h.mode for h in self.modules])
        snaps = [h.core.telemetry.snapshot() for h in self.modules]  # one per module
        r["coverage"].append([_snapshot_coverage(snap) for snap in snaps])
        for snap in snaps:
            self.tlm_hash.update(_hash_json(snap).encode())
        for x in (self.plant.points_I(), *self.plant.target_pose_I()):
            self.tlm_hash.update(np.ascontiguousarray(x).tobytes())

    def _take_peaks(self) -> tuple[np.ndarray, float, float, float]:
        """The plant's peaks since the last take, also kept for the next record."""
        arm, peak, strain, pen = self.plant.take_record_peaks()
        np.maximum(self._acc_arm, arm, out=self._acc_arm)
        self._acc_peak = max(self._acc_peak, peak)
        return arm, peak, strain, pen

    def _capture_sample(self) -> None:
        """One frame of the capture window (tethered phase): per-arm tension peak, the
        every-step tension peak, strain and penetration of that frame."""
        arm, peak, strain, pen = self._take_peaks()
        self.capture_series.append([self.t, *arm.tolist(), peak, strain, pen])

    def _done(self) -> str:
        live = self._live
        if self.plant.error is not None:
            return f"plant stopped: {self.plant.error}"
        if not live:
            return "every module lost"
        if (
            self.plant.phase != LATCHED
            and self.t >= self.plant.t0_scene + self.cfg.capture_timeout_s
        ):
            n = sum(t is not None for t in self.plant.latched_at)
            return f"capture timeout: {n} of 3 modules latched by {self.cfg.capture_timeout_s} s"
        modes = [h.mode for h in live]
        if modes.count(SAFE) == len(modes):  # every live module in SAFE
            return "every live module in SAFE"
        phases = self.phases
        entered = [phases[h.module_id].get(DISPOSAL) for h in live]
        if (
            None not in entered
            and all(self._inflated(h.module_id - 1) for h in live)
            and self.t - max(e for e in entered if e is not None) >= self.cfg.disposal_s
        ):
            return "disposal complete: every live module inflated and beaconing"
        if self.t >= self.cfg.max_s - 1e-9:
            return f"max_s = {self.cfg.max_s:g} s reached"
        return ""

    def run(self) -> dict[str, Any]:
        """Fly until done; write the outputs; return the summary."""
        cfg = self.cfg
        kind = self.modules[0].kind
        self._say(f"sitl: scene {cfg.scene!r} seed {cfg.seed} start {cfg.start}, flight "
                  f"software: {kind}, plant: {self.plant.phase}")  # fmt: skip
        record_every = max(1, round(cfg.frame_hz / cfg.record_hz))
        bar = self.bar
        last_phase = self.plant.phase
        n_switch = len(self.plant.switches)
        closed = False
        self._record()
        while True:
            self._apply_faults()
            self._frame()
            if len(self.plant.switches) > n_switch:
                for sw in self.plant.switches[n_switch:]:
                    self._say(f"t = {sw['t_s']:9.2f} s  plant → {sw['model']}: {sw['what']}")
                n_switch = len(self.plant.switches)
            if self.plant.phase == TETHERED and self.plant.error is None:
                self._capture_frame()
                self._capture_sample()
            elif self.plant.phase == LATCHED and self.capture_frames and not closed:
                self._capture_frame()  # the first latched frame closes the capture
                closed = True
            if self.frame % record_every == 0 or self.plant.phase != last_phase:
                self._record()
                last_phase = self.plant.phase
            if bar is not None and self.frame % 50 == 0:
                bar.set_total(self._expected_end_s())
                bar.update(self.t, f"t = {self.t:.0f} s  {self.plant.phase}")
            reason = self._done()
            if reason:
                self.end_reason = reason
                break
        if bar is not None:
            bar.set_total(self.t)
            bar.close(self.end_reason)
        self._record()
        self._say(f"t = {self.t:9.2f} s  end: {self.end_reason}")
        from sim.sitl.map_downlink import downlink_maps

        self.map_delivery = downlink_maps(self)
        summary = self.summary()
        if self.out is not None:
            from sim.sitl.outputs import write_outputs

            write_outputs(self, summary)
            self.ground.close()  # the archive file is complete
        else:
            self.ground.archive.commit()  # in memory: kept open for the caller
        return summary

    def _capture_frame(self) -> None:
        tr, tq = self.plant.target_pose_I()
        x = self.plant.points_I()
        q = self.plant.state.q.copy()
        self.capture_frames.append((self.t, x, np.concatenate([tr, tq]), q))

    # ------------------------------------------------------------------ summary
    def _map_truth(self, live: list[int]) -> dict[str, Any]:
        """The live modules' flight maps (together and each) against the true target
        (``sim.sitl.map_truth``; a sample is mapped within 1.5 voxels of a map point)."""
        from sim.sitl.map_truth import map_truth

        verts = np.asarray(self.plant.model.vertices, dtype=float)
        maps = {}
        for k in range(3):
            app = getattr(self.modules[k].obj, "apps", {}).get("mapping")
            if app is not None and hasattr(app, "map"):
                maps[k] = (app.map.points(), 1.5 * app.map.voxel_m)
        radius = max((r for _, r in maps.values()), default=0.03)
        union = [maps[k][0] for k in live if k in maps]
        pts = np.concatenate(union) if union else np.zeros((0, 3))
        need = self.cfg.required_coverage
        return {
            **map_truth(pts, verts, radius),
            "required_coverage": self.scene.mapping.required_coverage if need is None else need,
            "radius_m": radius,
            "per_module": {str(k + 1): map_truth(p, verts, r) for k, (p, r) in maps.items()},
        }

    def _crawl_report(self) -> dict[str, Any]:
        """Crawl steps, edges crossed, distance (m) and grip energy (J) per module (zeros
        when the modules never latched onto the rigid assembly)."""
        c = self.plant.crawler
        if c is None:
            M = self.plant.n_modules
            return {"steps": [0] * M, "edges_crossed": [0] * M, "distance_m": [0.0] * M,
                    "grip_energy_j": [0.0] * M}  # fmt: skip
        return c.summary()

    def summary(self) -> dict[str, Any]:
        """The run's results (``summary.json``)."""
        from sim.sitl.outputs import ballistic

        live = [k for k in range(3) if self.alive[k]]
        latched = [k + 1 for k, t in enumerate(self.plant.latched_at) if t is not None]
        captured = self.plant.phase == LATCHED and self.plant.error is None
        inflated = [k + 1 for k in range(3) if self._inflated(k)]
        cov = [c for c in (_coverage(self.modules[k]) for k in live) if c is not None]
        bc = ballistic(self, inflated if captured else [])
        failures = []
        if not captured:
            failures.append("not captured: " + (self.end_reason or "no latch"))
        if captured and not inflated:
            failures.append("no drag device inflated")
        if self.modules[0].kind != "fsw.flight":
            failures.append("flight software: harness only (fsw.flight.build_module absent): "
                            "no mission apps flew")  # fmt: skip
        truth = self._map_truth(live)
        need = truth["required_coverage"]
        if need > 0.0 and truth["coverage"] < need:
            failures.append(f"map coverage {truth['coverage']:.3f} of the true surface < "
                            f"{need:.2f} required")  # fmt: skip
        delivery = getattr(self, "map_delivery", None)
        if delivery is not None:
            truth["delivered"] = delivery["delivered"]
            truth["delivery"] = delivery["per_module"]
            if not delivery["delivered"]:
                why = delivery.get("reason") or {
                    m: v["failure"] for m, v in delivery["per_module"].items() if v["failure"]
                }
                failures.append(f"map not delivered: {why}")
        safe = {h.module_id: _safe_reason(h) for h in self.modules if h.mode == SAFE}
        wall = time.perf_counter() - self.wall0
        return {
            "ok": not failures,
            "failures": failures,
            "scene": self.cfg.scene,
            "scene_name": self.scene.name,
            "scene_description": self.scene.description,
            "scene_sha256": scene_sha256(self.scene),
            "seed": self.cfg.seed,
            "start": self.cfg.start,
            "flight_software": self.modules[0].kind,
            "flight_params_set_by_sitl": self.flight_params,
            "end_reason": self.end_reason,
            "phases": {str(m): dict(p) for m, p in self.phases.items()},
            "final_modes": {str(h.module_id): h.mode for h in self.modules},
            "safe_reasons": {str(m): r for m, r in safe.items()},
            "captured": captured,
            "latched_modules": latched,
            "latched_at_s": {str(k + 1): t for k, t in enumerate(self.plant.latched_at)},
            "first_contact_s": {str(k + 1): t for k, t in enumerate(self.plant.first_contact)},
            "contact_frames": {str(k + 1): n for k, n in enumerate(self.plant.contact_frames)},
            "lost_modules": [k + 1 for k in range(3) if not self.alive[k]],
            "map_coverage": max(cov) if cov else None,
            "map_coverage_per_module": {str(k + 1): _coverage(self.modules[k]) for k in range(3)},
            "map": truth,
            "crawl": self._crawl_report(),
            "inflated_modules": inflated,
            **bc,
            "delta_v_used_mps": {
                str(k + 1): float(v) for k, v in enumerate(self.plant.delta_v_mps)
            },
            "plant_switches": self.plant.switches,
            "faults": self.fault_log,
            "fdir": _fdir_report(self.modules, self.fault_log),
            "crosslink_attack": self._attack_report(),
            "ground": self.ground.report(),
            "peak_tension_n": self.plant.peak_tension_n(),
            "telemetry_sha256": self.tlm_hash.hexdigest(),
            "frames": self.frame,
            "sim_s": self.t,
            "wall_s": wall,
            "real_time_factor": self.t / wall if wall > 0 else None,
        }

    def _attack_report(self) -> dict[str, Any] | None:
        """The crosslink attack's frames sent by kind and the crosslink messages each
        module's swarm app rejected (``swarm.XL_REJECTED``); None without an attack."""
        if self.attacker is None:
            return None
        rejected: dict[str, Any] = {}
        for h in self.modules:
            try:
                rejected[str(h.module_id)] = h.core.telemetry.channel("swarm.XL_REJECTED").value
            except ValueError:  # no swarm app (harness): nothing authenticates
                rejected[str(h.module_id)] = None
        return {"sent": dict(self.attacker.sent), "rejected": rejected,
                "heard": len(self.attacker.heard)}  # fmt: skip


#: flight FDIR events (component, event name) and the injected fault kind each answers
FDIR_EVENTS = {
    ("adcs", "WHEEL_STUCK"): ("wheel-stuck",),
    ("capture", "TETHER_FAULT"): ("tether-break", "tether-slack", "tether-snag"),
}


def _fdir_report(modules: list[FlightHandle], fault_log: list[dict[str, Any]]) -> dict[str, Any]:
    """Flight FDIR detections (``detections``: module, time, event, text) and, for each
    injected fault FDIR answers, its detection delay (s from injection to the module's
    first matching event; None: not detected)."""
    detections: list[dict[str, Any]] = []
    answers: list[tuple[str, ...]] = []  # the fault kinds each detection answers
    for h in modules:
        for e in h.core.events.records():
            if (e.component, e.name) in FDIR_EVENTS:
                detections.append({"module": h.module_id, "t_s": round(e.t_ns * 1e-9, 6),
                                   "event": f"{e.component}.{e.name}", "text": e.text})  # fmt: skip
                answers.append(FDIR_EVENTS[(e.component, e.name)])
    delays = []
    for f in fault_log:
        kind, _, rest = f["fault"].partition("=")
        if not any(kind in kinds for kinds in FDIR_EVENTS.values()):
            continue
        mid = int(rest[0])
        hits = [float(d["t_s"]) for d, a in zip(detections, answers, strict=True)
                if d["module"] == mid and d["t_s"] >= f["t_s"] and kind in a]  # fmt: skip
        delay = round(min(hits) - f["t_s"], 6) if hits else None
        delays.append({"fault": f["fault"], "detection_delay_s": delay})
    return {"detections": detections, "faults": delays}


def _coverage(h: FlightHandle) -> float | None:
    """Map coverage (0..1) the module's mapping app reports, if it has such a channel."""
    return _snapshot_coverage(h.core.telemetry.snapshot())


def _snapshot_coverage(snap: dict[str, Any]) -> float | None:
    """``_coverage`` of a telemetry snapshot already taken: the first channel, in the
    snapshot's order, whose name has "coverage" in it and whose value is a number."""
    names = _COVERAGE_NAMES.get(keys := tuple(snap))
    if names is None:  # the names with "coverage", in order: once per set of channels
        names = _COVERAGE_NAMES[keys] = tuple(n for n in keys if "coverage" in n.lower())
    for name in names:
        value = snap[name]
        if isinstance(value, int | float):
            return float(value)
    return None


#: snapshot keys (in order) -> those of them with "coverage" in the name
_COVERAGE_NAMES: dict[tuple[str, ...], tuple[str, ...]] = {}


#: ``json.dumps(snap, sort_keys=True, default=repr)`` without a new encoder per call
_hash_json = json.JSONEncoder(sort_keys=True, default=repr).encode


def _safe_reason(h: FlightHandle) -> str:
    recs = [r for r in h.core.events.records() if "SAFE" in r.name.upper() or "safe" in r.text]
    return recs[-1].text if recs else "SAFE (no event text)"
