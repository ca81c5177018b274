"""The SITL plant: ``sim.physics`` while the tether matters, a rigid assembly once latched,
and the per-module adapter that the device emulators see (``PlantView``/``PlantInputs``).

Phases of the plant (each switch is logged in ``SitlPlant.switches`` with its time and
reason):

- ``coast`` (first ``coast_s`` seconds, optional): the deployed star flies toward the
  target in its taut, unspun shape before the reference scene's initial conditions are
  reached. No tether load exists in it (no spin, the thrusters only nudge the whole
  formation), so the tether is not stepped: the formation translates as one body
  (thrust adds ΣF/m_total) and each module's attitude is a free rigid body with its wheels
  (``sim.sitl.rigid``, RK4). The target moves back from its scene state: a cube's inertia
  is isotropic, so its torque-free spin is a uniform rotation (exact); other shapes use
  the same constant-rate approximation (logged). At ``t = coast_s`` the formation's
  offset, velocity change, attitudes, momenta and wheels are handed to the compiled
  scene state (whose own time then runs from 0);

- ``tethered``: the compiled scene (``sim.physics``): tether nodes, modules, target,
  contact, stepped at the scene's ``dt_s`` inside each 50 Hz frame. The actuator inputs of
  the emulators enter the data's ``inputs`` (``sim.physics.model.Actuators``) before each
  frame; the model is the compiled one with the thruster force model switched on (the
  scene's own compile leaves thrusters out when the scene has no constant thrust).
- a module **latches** when its gripper is engaged (``sim.sitl.payload``) while any of
  its corners touches the target (checked ``contact_checks`` times per frame); the latch
  time is recorded. ``sim.physics`` has no joint, so until every module has latched a
  latched module still moves freely in the tether model (an approximation, for the
  fraction of a second between the first and the last latch);
- ``latched``: once every module still flying has latched (a lost module is carried
  along on its wrapped tether, logged), the tether carries no load (every node moves
  with the target) and leaves the model: target + modules + the tether's nodes (as point
  masses) become one rigid body with the modules' wheel momenta (``sim.sitl.rigid``),
  stepped by RK4 at ``rigid_dt_s``. Linear and angular momentum are carried over exactly.

Module conventions (scene ``ModuleSpec``): body ``B``, tether attachment and the nozzle
chip on the −x face, thrust along +x *(nozzle layout assumed: four nozzles at
(−s/2, ±c, ±c), c = ``nozzle_offset_m``)*; camera at the body origin looking along +z
of ``B`` (``sim.devices.plant.target_in_camera`` default, the flight ADCS's mount);
wheels along the body axes with inertia ``wheel_inertia_kgm2`` each *(assumed)*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sim.devices.plant import target_in_camera
from sim.physics import run as physics
from sim.physics.model import Actuators, Data, Model
from sim.sitl.crawl import Crawler, CrawlParams, SurfaceWalker
from sim.sitl.environment import Environment
from sim.sitl.rigid import Body, RigidAssembly, assembly_loads, cross3

COAST, TETHERED, LATCHED = "coast", "tethered", "latched"


@dataclass
class PlantParams:
    """SITL-side plant parameters *(assumed)*."""

    wheel_inertia_kgm2: float = 2.9e-6
    nozzle_offset_m: float = 0.03
    rigid_dt_s: float = 0.01
    link_range_m: float = 500.0e3
    altitude_m: float = 500.0e3
    crawl: CrawlParams = field(default_factory=CrawlParams)


@dataclass
class ModuleInputs:
    """Zero-order-hold actuator outputs of one module (set by its emulators)."""

    wheel_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    nozzle_thrust: np.ndarray = field(default_factory=lambda: np.zeros(4))
    mass_flow_kg_s: float = 0.0
    dipole_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inflation_pa: float = 0.0
    stuck_axes: set[int] = field(default_factory=set)  # seized wheels (fault)
    stuck_open: bool = False  # nozzles stuck open (fault)


class SitlPlant:
    """The phase-switching plant of one scene (see the module docstring)."""

    def __init__(
        self,
        model: Model,
        state: Data,
        params: PlantParams | None = None,
        coast_s: float = 0.0,
    ) -> None:
        self.p = params or PlantParams()
        M = model.n_modules
        km = model.kernel
        self.model = replace(model, kernel=km._replace(forces=km.forces._replace(thrust=True)))
        state.inputs = Actuators.zeros(M)  # the emulators' inputs replace the scene's
        self.state = state
        self.env = Environment(self.p.altitude_m)
        self.inputs = [ModuleInputs() for _ in range(M)]
        self.n_modules = M
        self.rigid: RigidAssembly | None = None
        #: the latched modules' crawl steps (exists once the rigid assembly does)
        self.crawler: Crawler | None = None
        #: counts re-seats, so pose caches keyed on the time also see a crawl step
        self.pose_epoch = 0
        self.latched_at: list[float | None] = [None] * M
        self.delta_v_mps = np.zeros(M)
        self.switches: list[dict[str, Any]] = [
            {
                "t_s": 0.0,
                "model": TETHERED,
                "what": f"compiled scene {model.name!r}: {model.n_nodes} tether nodes, "
                f"{M} modules, target; {model.report.method_name} at dt = {model.dt_s:g} s",
                "models_on": [*model.report.models_on, "thrusters (SITL actuator inputs)"],
                "left_out": [
                    e["model"] for e in model.report.left_out if e["model"] != "thrusters"
                ],
            }
        ]
        self.lost: set[int] = set()
        #: modules whose gripper spines are engaged (set by the gripper emulator)
        self.engaged: set[int] = set()
        #: modules whose tether is cut at the attachment (fault ``tether-break``)
        self.cut: set[int] = set()
        #: load-pin faults: fraction of the load that reaches the pin (``tether-slack``),
        #: a held load the pin reads on top (``tether-snag``), N
        self.pin_fraction = np.ones(M)
        self.pin_extra_n = np.zeros(M)
        #: contact checks per frame in the tethered phase (a bounce lasts milliseconds)
        self.contact_checks = 10
        #: first check with a module corner touching the target, and how many checks
        self.first_contact: list[float | None] = [None] * M
        self.contact_frames = [0] * M
        self.t0_scene = float(coast_s)
        self.arm_length_m = float(model.l0[1] * (model.nodes_per_arm + 1))
        self.error: physics.PhysicsGuardError | None = None
        self._stats = physics.new_stats(self.model)
        s = model.box_B[:, 0].max() * 2.0
        c = self.p.nozzle_offset_m
        self.nozzle_r_B = np.array([[-s / 2, c, c], [-s / 2, -c, c], [-s / 2, -c, -c],
                                    [-s / 2, c, -c]])  # fmt: skip
        self._idle_tau: tuple[float, float, float] | None = None  # see ``_actuation``
        self._latched_bufs: tuple[np.ndarray, ...] | None = None  # see ``_step_latched``
        self._idle_rows: list[bool] = []
        self._rigid_n: dict[tuple[float, float], int] = {}  # RK4 steps per (frame, RK4 dt)
        self.module_mass = float(model.mass[model.n_nodes]) - 0.0
        self.t_s = 0.0
        self._cache_t = -1.0
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._tension_t = -1.0
        self._tension = np.zeros(model.n_points)
        #: peak attachment tension of each module since its load pin was last read, N
        self._peak_load = np.zeros(M)
        #: since the last ``take_record_peaks``: per arm the largest segment tension at the
        #: contact checks, N; and the kernels' every-step strain maximum (``new_stats``)
        self._record_arm_peak = np.zeros(M)
        self._record_stats = physics.new_stats(self.model)
        physics.warm_up(self.model, self.state)
        self.coast: list[RigidAssembly] | None = None
        if coast_s > 0.0:
            self._start_coast(coast_s)

    @property
    def phase(self) -> str:
        """COAST while the coast assemblies fly, LATCHED once the rigid assembly exists,
        else TETHERED (held once: by which phase objects exist)."""
        if self.coast is not None:
            return COAST
        return TETHERED if self.rigid is None else LATCHED

    # ------------------------------------------------------------------ geometry
    def module_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(r_I (3,), R_IB (3, 3)) of module ``k``."""
        if self._cache_t != self.t_s:
            self._cache.clear()
            self._cache_t = self.t_s
        hit = self._cache.get(k)
        if hit is not None:
            return hit
        if self.coast is not None:
            out = (self._coast_x(self.model.n_nodes + k), self.coast[k].R_IT())
        elif self.rigid is None:
            st = self.state
            out = (st.x[self.model.n_nodes + k].copy(), Rotation.from_quat(st.q[k]).as_matrix())
        else:
            rg = self.rigid
            out = (rg.module_x_I(k), rg.R_IT() @ rg.R_TB[k])
        self._cache[k] = out
        return out

    def module_w_B(self, k: int) -> np.ndarray:
        """Body rate (3,) of module ``k``, rad/s, in its ``B``."""
        if self.coast is not None:
            return self.coast[k].w_T()
        if self.rigid is None:
            st, m = self.state, self.model
            R = self.module_pose(k)[1]
            return (R.T @ st.L[k] - st.hw[k]) / m.inertia_B[k]
        return self.rigid.R_TB[k].T @ self.rigid.w_T()

    def wheel_momentum(self, k: int) -> np.ndarray:
        """Wheel momenta (3,) of module ``k``, N·m·s, in ``B``."""
        if self.coast is not None:
            return self.coast[k].hw[0].copy()
        return (self.state.hw[k] if self.rigid is None else self.rigid.hw[k]).copy()

    def target_pose_I(self) -> tuple[np.ndarray, np.ndarray]:
        """Target centre (3,) and q_IT (4,)."""
        if self.coast is not None:
            dt = self.t_s - self.t0_scene  # < 0: before the scene's initial state
            st = self.state
            w_I = Rotation.from_quat(st.tq).apply(
                Rotation.from_quat(st.tq).inv().apply(st.tL) / self.model.target_inertia
            )
            q = (Rotation.from_rotvec(w_I * dt) * Rotation.from_quat(st.tq)).as_quat()
            return st.tr + st.tv * dt, q
        if self.rigid is None:
            return self.state.tr.copy(), self.state.tq.copy()
        return self.rigid.target_r_I(), self.rigid.q.copy()

    def points_I(self) -> np.ndarray:
        """Tether node and module positions (P, 3) in ``I`` (tethered: the plant's; latched:
        carried rigidly with the target)."""
        if self.coast is not None:
            return self.state.x + self._coast_offset()
        if self.rigid is None:
            return self.state.x.copy()
        R = self.rigid.R_IT()
        return self.rigid.X + (self._points_T - self.rigid.c_T) @ R.T

    def tether_tension_n(self) -> np.ndarray:
        """Largest segment tension (M,) of each arm, N (0 in coast and once latched)."""
        if self.rigid is not None or self.coast is not None:
            return np.zeros(self.n_modules)
        t = self._tensions()
        return np.array([t[self.model.arm_points(a)[1:]].max() for a in range(self.n_modules)])

    def _tensions(self) -> np.ndarray:
        if self._tension_t != self.t_s:
            self._tension = physics.tensions(self.model, self.state)
            self._tension_t = self.t_s
        return self._tension

    def attachment_tension_n(self, k: int) -> float:
        """Tension of module ``k``'s last segment (its load pin) now, N.

        Coast: quasi-static load of a taut, massless tether on an unspun formation — the
        module's thrust component along its arm (outward), while the nozzles fire; 0
        otherwise (between pulses a free module is not pulled by anything)."""
        if self.rigid is not None or k in self.cut:
            return 0.0
        if self.coast is not None:
            return self._coast_load(k, self.inputs[k].nozzle_thrust)
        return float(self._tensions()[self.model.n_nodes + k])

    def _coast_load(self, k: int, nozzle_thrust: np.ndarray) -> float:
        """Coast load pin of module ``k`` under nozzle thrusts (4,), N (see above)."""
        m, N = self.model, self.model.n_nodes
        assert self.coast is not None
        arm = m.arm_points(k)
        e = self.state.x[N + k] - self.state.x[arm[-2]]
        e /= np.linalg.norm(e)
        f_I = self.coast[k].R_IT() @ np.array([float(np.sum(nozzle_thrust)), 0.0, 0.0])
        return max(0.0, float(e @ f_I))

    def note_thrust(self, k: int, nozzle_thrust: np.ndarray) -> None:
        """A nozzle command of module ``k`` took effect now (the emulator's instantaneous
        thrust, before the frame's mean is held): in coast its load enters the peak."""
        if self.coast is not None and self.rigid is None and k not in self.cut:
            load = self._coast_load(k, nozzle_thrust)
            self._peak_load[k] = max(self._peak_load[k], load)

    def _note_attachment_tensions(self) -> None:
        """Tethered: the attachment tensions now enter each module's peak."""
        tensions = self._tensions()
        t = tensions[self.model.n_nodes :]
        np.maximum(self._peak_load, t, out=self._peak_load)
        for a in range(self.n_modules):
            arm = tensions[self.model.arm_points(a)[1:]].max()
            self._record_arm_peak[a] = max(self._record_arm_peak[a], arm)

    def _merge_record_stats(self) -> None:
        """The record interval's kernel statistics into the run's (maxima and their
        segment / point)."""
        s, r = self._stats, self._record_stats
        if r[0] > s[0]:
            s[0], s[1] = r[0], r[1]
        if r[2] > s[2]:
            s[2], s[3] = r[2], r[3]
        if r[4] >= 0:
            s[4] = r[4]

    def peak_tension_n(self, stats: np.ndarray | None = None) -> float:
        """Largest elastic segment tension k (l − l0) = k l0 · strain at any force
        evaluation of the kernels, N, over the run (or the given ``new_stats`` array)."""
        st = self._stats if stats is None else stats
        seg = int(st[1])
        if seg < 1 or not np.isfinite(st[0]):
            return 0.0
        return float(self.model.k[seg] * self.model.l0[seg] * max(st[0], 0.0))

    def take_record_peaks(self) -> tuple[np.ndarray, float, float, float]:
        """Since the last call: per arm the largest segment tension at the contact checks
        and now (M,) [N]; the largest tension at any step [N], strain and penetration [m]
        at any step; all restart."""
        arm = np.maximum(self._record_arm_peak, self.tether_tension_n())
        r = self._record_stats
        peak = max(self.peak_tension_n(r), float(arm.max(initial=0.0)))
        strain, penetration = max(float(r[0]), 0.0), float(r[2])
        self._record_arm_peak[:] = 0.0
        r[0], r[1], r[2], r[3] = -np.inf, -1, 0.0, -1
        return arm, peak, strain, penetration

    def take_peak_tension_n(self, k: int) -> float:
        """Largest attachment tension of module ``k`` since the last call (or now), N; the
        peak then restarts (a peak-hold load pin read out and reset by each sample).

        Coast: the instantaneous thrust of each pulse (a 2 ms pulse shorter than the frame
        is held as its frame mean by the plant, but the pin sees the full thrust).
        Tethered: the tension at each of the ``contact_checks`` points of every frame."""
        peak = max(float(self._peak_load[k]), self.attachment_tension_n(k))
        self._peak_load[k] = 0.0
        return peak * float(self.pin_fraction[k]) + float(self.pin_extra_n[k])

    def cut_tether(self, k: int) -> None:
        """Fault: module ``k``'s tether parts at its attachment now — its last segment loses
        stiffness and damping (tethered), its load pin reads 0 from now on. In coast the
        formation still translates as one body (the free module's drift over the second
        the fault lasts there is left out); once latched the tether carries no load anyway."""
        self.cut.add(k)
        i = self.model.n_nodes + k
        self.model.k[i] = 0.0
        self.model.d[i] = 0.0
        self._tension_t = -1.0
        self._peak_load[k] = 0.0
        what = f"module {k + 1}'s tether cut at its attachment"
        self.switches.append({"t_s": self.t_s, "model": "tether-break", "what": what})

    def in_contact(self, k: int) -> bool:
        """Whether a corner of module ``k`` touches the target now."""
        if self.rigid is not None:
            return self.latched_at[k] is not None
        if self.coast is not None:
            return False
        return bool(self.state.in_cm[k].any())

    def try_latch(self, k: int) -> bool:
        """Latch module ``k`` if it touches the target (its gripper is engaged)."""
        if self.latched_at[k] is None and self.rigid is None and self.in_contact(k):
            self.latched_at[k] = self.t_s
            self.switches.append(
                {
                    "t_s": self.t_s,
                    "model": "latch",
                    "what": f"module {k + 1} latched (gripper engaged, in contact)",
                }
            )
        return self.latched_at[k] is not None

    # ------------------------------------------------------------------ coast
    def _start_coast(self, coast_s: float) -> None:
        m, st = self.model, self.state
        N = m.n_nodes
        self.coast = []
        for k in range(self.n_modules):
            body = Body(float(m.mass[N + k]), m.inertia_B[k].copy(), np.zeros(3), st.q[k].copy())
            wheels = Body(0.0, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
            R = Rotation.from_quat(st.q[k])
            a = RigidAssembly(Body(body.mass, body.inertia, np.zeros(3), np.array([0, 0, 0, 1.0])),
                              [wheels], np.zeros((0, 4)), st.q[k], st.x[N + k], st.v[N + k],
                              st.L[k], st.hw[k])  # fmt: skip
            del R
            self.coast.append(a)
        self._coast_dx = np.zeros(3)  # formation displacement beyond v0 t
        self._coast_dv = np.zeros(3)
        self._mass_all = float(m.mass.sum())
        iso = bool(np.ptp(m.target_inertia) < 1e-9 * m.target_inertia.max())
        self.switches.insert(0, {
            "t_s": 0.0, "model": COAST,
            "what": f"coast for {coast_s:g} s toward the scene's initial state: tether not "
                    f"stepped (no load: taut, unspun), formation translates as one body, "
                    f"{self.n_modules} module attitudes + wheels by RK4 at "
                    f"{self.p.rigid_dt_s:g} s; target back-propagated at constant rate "
                    f"({'exact: isotropic inertia' if iso else 'approximation: not isotropic'})",
        })  # fmt: skip

    def _coast_offset(self) -> np.ndarray:
        v0 = self.state.v[0]
        return v0 * (self.t_s - self.t0_scene) + self._coast_dx

    def _coast_x(self, i: int) -> np.ndarray:
        return self.state.x[i] + self._coast_offset()

    def _step_coast(self, dt_s: float, F: np.ndarray, tau: np.ndarray, tw: np.ndarray) -> None:
        assert self.coast is not None
        n = max(1, math.ceil(dt_s / self.p.rigid_dt_s - 1e-9))
        F_I = np.zeros(3)
        zero = np.zeros(3)
        for k, a in enumerate(self.coast):
            F_I += a.R_IT() @ F[k]
            a.step(n, dt_s / n, zero, tau[k], zero, tw[k : k + 1])
        acc = F_I / self._mass_all
        self._coast_dx += self._coast_dv * dt_s + 0.5 * acc * dt_s * dt_s
        self._coast_dv += acc * dt_s
        self.t_s += dt_s
        if self.t_s >= self.t0_scene - 1e-9:
            self._end_coast()

    def _end_coast(self) -> None:
        assert self.coast is not None
        _m, st = self.model, self.state
        st.x += self._coast_dx
        st.v += self._coast_dv
        for k, a in enumerate(self.coast):
            st.q[k] = a.q
            st.L[k] = a.H
            st.hw[k] = a.hw[0]
        self.coast = None
        self.switches.append({
            "t_s": self.t_s, "model": TETHERED,
            "what": "hand-over to the compiled scene (tether, contact, friction stepped); "
                    f"formation offset {np.round(self._coast_dx, 4).tolist()} m, "
                    f"velocity change {np.round(self._coast_dv, 5).tolist()} m/s from thrust",
        })  # fmt: skip

    # ------------------------------------------------------------------ stepping
    def _actuation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F_B (M, 3), τ_B (M, 3) thrusters (+ magnetorquers while tethered), wheel torque
        (M, 3)); latched, the magnetic torque is added in ``I`` by ``_step_rigid``."""
        M = self.n_modules
        F = np.zeros((M, 3))
        tau = np.zeros((M, 3))
        tw = np.zeros((M, 3))
        tethered = self.rigid is None
        b_I = self.env.b_I_t(self.t_s) if tethered else None  # latched: not used here
        ny, nz = self.nozzle_r_B[:, 1], self.nozzle_r_B[:, 2]
        if self._idle_tau is None:  # the exact floats the general path gives for no thrust
            z4 = np.zeros(4)
            self._idle_tau = (float(z4.sum()), float(nz @ z4), -float(ny @ z4))
        idle_f, idle_t1, idle_t2 = self._idle_tau
        for k, u in enumerate(self.inputs):
            f = u.nozzle_thrust
            if any(f.tolist()):  # (as ``f.any()``, NaN included, at a fraction of its cost)
                F[k, 0] = float(f.sum())
                # Σ r_i × (f_i, 0, 0) = (0, Σ z_i f_i, −Σ y_i f_i)
                tau[k, 1] = float(nz @ f)
                tau[k, 2] = -float(ny @ f)
            else:  # no nozzle open (nearly every frame): skip the dot products
                F[k, 0], tau[k, 1], tau[k, 2] = idle_f, idle_t1, idle_t2
            if tethered and u.dipole_B.any():
                R = self.module_pose(k)[1]
                tau[k] += cross3(u.dipole_B, R.T @ b_I)  # m × B, in B
            tw[k] = u.wheel_torque
        return F, tau, tw

    def step_frame(self, dt_s: float) -> None:
        """Advance by one frame ``dt_s`` with the held actuator inputs."""
        if self.error is not None:
            raise RuntimeError(f"the plant stopped: {self.error}")
        if self.phase == LATCHED:
            self._step_latched(dt_s)
            return
        F, tau, tw = self._actuation()
        self.delta_v_mps += np.abs(F[:, 0]) / self.module_mass * dt_s
        if self.phase == COAST:
            self._step_coast(dt_s, F, tau, tw)
        else:
            self._step_tethered(dt_s, F, tau, tw)

    def _step_tethered(self, dt_s: float, F: np.ndarray, tau: np.ndarray, tw: np.ndarray) -> None:
        m = self.model
        u = self.state.inputs
        u.thrust_B[:] = F
        u.torque_B[:] = tau
        u.wheel_torque_B[:] = tw
        n = max(1, round(dt_s / m.dt_s))
        chunks = min(self.contact_checks, n)
        done = 0
        for c in range(chunks):  # contact (and a latch) is checked after each chunk
            steps = (n * (c + 1)) // chunks - done
            try:
                physics.step(m, self.state, steps, self._record_stats)
                self._merge_record_stats()
            except physics.PhysicsGuardError as err:
                self._merge_record_stats()
                self.error = err
                self.t_s = self.t0_scene + float(self.state.t_s)
                self.switches.append(
                    {"t_s": self.t_s, "model": "stopped", "what": f"physics guard: {err}"}
                )
                return
            done += steps
            self.t_s = self.t0_scene + float(self.state.t_s)
            self._note_attachment_tensions()
            for k in range(self.n_modules):
                if self.state.in_cm[k].any():
                    self.contact_frames[k] += 1
                    if self.first_contact[k] is None:
                        self.first_contact[k] = self.t_s
                    if k in self.engaged:
                        self.try_latch(k)
        flying = [k for k in range(self.n_modules) if k not in self.lost]
        if flying and all(self.latched_at[k] is not None for k in flying):
            self._switch_to_rigid()

    def _switch_to_rigid(self) -> None:
        m, st = self.model, self.state
        N, M = m.n_nodes, m.n_modules
        R_IT = Rotation.from_quat(st.tq)
        to_T = R_IT.inv()
        target = Body(m.target_mass, m.target_inertia.copy(), np.zeros(3), np.array([0, 0, 0, 1.0]))
        mods = [
            Body(float(m.mass[N + k]), m.inertia_B[k].copy(), to_T.apply(st.x[N + k] - st.tr),
                 (to_T * Rotation.from_quat(st.q[k])).as_quat())
            for k in range(M)
        ]  # fmt: skip
        pts_T = to_T.apply(st.x[:N] - st.tr)
        points = np.column_stack([m.mass[:N], pts_T])
        self._points_T = np.vstack([pts_T, np.array([b.p_T for b in mods])])
        mass_all = np.concatenate([m.mass, [m.target_mass]])
        x_all = np.vstack([st.x, st.tr[None, :]])
        v_all = np.vstack([st.v, st.tv[None, :]])
        X = (mass_all[:, None] * x_all).sum(axis=0) / mass_all.sum()
        V = (mass_all[:, None] * v_all).sum(axis=0) / mass_all.sum()
        H = np.cross(x_all - X, mass_all[:, None] * (v_all - V)).sum(axis=0)
        H += st.L.sum(axis=0) + st.tL
        self.rigid = RigidAssembly(target, mods, points, st.tq, st.tr, V, H, st.hw.copy())
        lost = (
            f" (lost, carried on their wrapped tether: {sorted(k + 1 for k in self.lost)})"
            if self.lost
            else ""
        )
        self.rigid.X = X  # exact centre of mass of everything (points included)
        self.set_rigid(self.rigid, self._points_T)
        self.switches.append({
            "t_s": self.t_s,
            "model": LATCHED,
            "what": f"modules {[k + 1 for k in range(M) if self.latched_at[k] is not None]} "
            f"latched{lost}: the tether carries no load and leaves the model "
                    f"({N} nodes, {m.n_points - 1} segments, contact and friction off); target + "
                    f"modules + nodes as one rigid body ({self.rigid.mass:.2f} kg) with "
                    f"{3 * M} wheel momenta, RK4 at dt = {self.p.rigid_dt_s:g} s",
            "momentum_carried_over": {"P_kgmps": (self.rigid.mass * V).tolist(),
                                      "H_Nms": H.tolist()},
        })  # fmt: skip

    def _step_latched(self, dt_s: float) -> None:
        """``step_frame`` of the latched phase: ``_actuation`` + Δv + the rigid step with
        the same floats, into arrays kept from frame to frame (the loads (M, 3), the
        dipoles) instead of new ones, and no Δv update while every nozzle is shut (it
        would add exact zeros to the non-negative sums)."""
        M = self.n_modules
        bufs = self._latched_bufs
        if bufs is None:
            bufs = self._latched_bufs = (np.zeros((M, 3)), np.zeros((M, 3)), np.zeros((M, 3)),
                                         np.zeros((M, 3)))  # fmt: skip
            self._idle_rows = [False] * M  # rows of F, tau that hold the idle floats now
        F, tau, tw, m_B = bufs
        idle_rows = self._idle_rows
        if self._idle_tau is None:
            self._actuation()  # fixes the idle floats
        idle_f, idle_t1, idle_t2 = self._idle_tau  # type: ignore[misc]
        ny, nz = self.nozzle_r_B[:, 1], self.nozzle_r_B[:, 2]
        thrust = False
        for k, u in enumerate(self.inputs):
            f = u.nozzle_thrust
            if any(f.tolist()):  # as in ``_actuation``
                thrust = True
                F[k, 0] = float(f.sum())
                tau[k, 1] = float(nz @ f)
                tau[k, 2] = -float(ny @ f)
                idle_rows[k] = False
            elif not idle_rows[k]:  # (rows still holding them from the last frame: as is)
                F[k, 0], tau[k, 1], tau[k, 2] = idle_f, idle_t1, idle_t2
                idle_rows[k] = True
            tw[k] = u.wheel_torque
            m_B[k] = u.dipole_B
        if thrust:
            self.delta_v_mps += np.abs(F[:, 0]) / self.module_mass * dt_s
        rg = self.rigid
        assert rg is not None
        F_T, tau_T, tau_I = assembly_loads(
            rg.R_IT(), rg.R_TB, rg.p_T, rg.c_T, F, tau, m_B, self.env.b_I_t(self.t_s)
        )
        key = (dt_s, self.p.rigid_dt_s)
        n = self._rigid_n.get(key)
        if n is None:
            n = self._rigid_n[key] = max(1, math.ceil(dt_s / self.p.rigid_dt_s - 1e-9))
        rg.step(n, dt_s / n, F_T, tau_T, tau_I, tw)
        self.t_s += dt_s
        if self.crawler is not None and self.crawler.pending:
            self._reseat(self.crawler.advance(self.t_s))

    def set_rigid(self, rigid: RigidAssembly, points_T: np.ndarray) -> None:
        """Fly ``rigid`` from now on (the latched phase), carrying ``points_T`` (P, 3: the
        points ``points_I`` reports, the modules' centres its last ``n_modules`` rows);
        the modules may crawl on it."""
        self.rigid = rigid
        self._points_T = points_T
        self.crawler = Crawler(SurfaceWalker(self.model.vertices, self.p.crawl), rigid)

    # ------------------------------------------------------------------ crawling
    def crawl_step(self, k: int, turn_rad: float, length_m: float) -> bool:
        """Start a crawl step of latched module ``k`` (``sim.sitl.crawl``); False when it
        cannot step now (not latched on the rigid assembly, lost, or already stepping)."""
        if self.crawler is None or self.latched_at[k] is None or k in self.lost:
            return False
        return self.crawler.start(k, self.t_s, turn_rad, length_m)

    def crawling(self, k: int) -> bool:
        """Whether module ``k`` is in the middle of a crawl step (its gripper released)."""
        return self.crawler is not None and self.crawler.stepping(k)

    def _reseat(self, moved: list[int]) -> None:
        """The re-seated modules' rows of the carried points, and no stale pose."""
        assert self.rigid is not None
        first = len(self._points_T) - self.n_modules
        for k in moved:
            self._points_T[first + k] = self.rigid.modules[k].p_T
        if moved:
            self._cache_t = -1.0
            self._cache.clear()
            self.pose_epoch += 1

    # ------------------------------------------------------------------ adapters
    def view(self, k: int) -> ModuleView:
        """The ``Plant`` (view + inputs) that module ``k``'s emulators use."""
        return ModuleView(self, k)


class ModuleView:
    """``sim.devices.plant.Plant`` for module ``k`` of a ``SitlPlant``."""

    def __init__(self, plant: SitlPlant, k: int) -> None:
        self.plant = plant
        self.k = k
        self.u = plant.inputs[k]
        self._vertices_T = plant.model.vertices
        self._cam_key: tuple[float, int, int, int] | None = None
        self._cam: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # --- PlantView
    def t_s(self) -> float:
        """Plant time, s."""
        return self.plant.t_s

    def w_B_radps(self) -> np.ndarray:
        """Body rate, rad/s, ``B``."""
        return self.plant.module_w_B(self.k)

    def b_B_t(self) -> np.ndarray:
        """Geomagnetic field, T, ``B``."""
        R = self.plant.module_pose(self.k)[1]
        return R.T @ self.plant.env.b_I_t(self.plant.t_s)

    def sun_B(self) -> np.ndarray | None:
        """Unit vector to the Sun in ``B`` (no eclipse, assumed)."""
        R = self.plant.module_pose(self.k)[1]
        return R.T @ self.plant.env.sun_I

    def wheel_speed_radps(self, axis: int) -> float:
        """Wheel speed relative to the body, rad/s (the element of ``wheel_momentum`` read
        in place: no copy of the momentum array per wheel per frame)."""
        p = self.plant
        if p.coast is not None:
            h = p.coast[self.k].hw[0][axis]
        elif p.rigid is None:
            h = p.state.hw[self.k][axis]
        else:
            h = p.rigid.hw[self.k][axis]
        return float(h / p.p.wheel_inertia_kgm2)

    def wheel_speeds_radps(self) -> list[float]:
        """The three wheel speeds at once (``wheel_speed_radps`` of axes 0, 1, 2: the same
        float divisions, elementwise)."""
        p = self.plant
        if p.coast is not None:
            h = p.coast[self.k].hw[0]
        elif p.rigid is None:
            h = p.state.hw[self.k]
        else:
            h = p.rigid.hw[self.k]
        return (h / p.p.wheel_inertia_kgm2).tolist()

    def _camera(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices_C, r_C, q_CT) now: computed once per plant state (keyed, like
        ``SitlPlant.module_pose``'s cache, on the plant time and phase objects; scipy's
        ``Rotation`` makes it ≈ 0.2 ms and the vision board asks twice per pose), and
        handed out as copies."""
        p = self.plant
        key = (p.t_s, id(p.rigid), id(p.coast), p.pose_epoch)
        if self._cam_key != key:
            r_B, R_IB = p.module_pose(self.k)
            tr, tq = p.target_pose_I()
            self._cam = target_in_camera(self._vertices_T, tr, tq, r_B,
                                         Rotation.from_matrix(R_IB).as_quat())  # fmt: skip
            self._cam_key = key
        assert self._cam is not None
        v, r, q = self._cam
        return v.copy(), r.copy(), q.copy()

    def target_vertices_C_m(self) -> np.ndarray:
        """Target vertices in the camera frame, m."""
        return self._camera()[0]

    def target_pose_C(self) -> tuple[np.ndarray, np.ndarray]:
        """Target centre and q_CT in the camera frame."""
        _, r, q = self._camera()
        return r, q

    def crawl_step(self, turn_rad: float, length_m: float) -> bool:
        """Start a crawl step of this module (``SitlPlant.crawl_step``)."""
        return self.plant.crawl_step(self.k, turn_rad, length_m)

    def crawling(self) -> bool:
        return self.plant.crawling(self.k)

    def extra_load_w(self) -> float:
        """Power the plant draws from this module's battery beyond its switched loads
        (the gripper while it steps), W."""
        c = self.plant.crawler
        return 0.0 if c is None else c.power_w(self.k)

    def link_range_m(self) -> float:
        """Distance to the ground station, m (assumed constant)."""
        return self.plant.p.link_range_m

    # --- PlantInputs
    def apply_wheel_torque_nm(self, axis: int, torque_nm: float) -> None:
        """Net torque on wheel ``axis`` (the body feels the opposite), N·m."""
        self.u.wheel_torque[axis] = 0.0 if axis in self.u.stuck_axes else torque_nm

    def apply_wheel_torques_nm(self, t0: float, t1: float, t2: float) -> None:
        """``apply_wheel_torque_nm`` of axes 0, 1, 2 in one call (stuck axes held at 0)."""
        u = self.u
        if u.stuck_axes:
            stuck = u.stuck_axes
            u.wheel_torque[:] = (0.0 if 0 in stuck else t0, 0.0 if 1 in stuck else t1,
                                 0.0 if 2 in stuck else t2)  # fmt: skip
        else:
            u.wheel_torque[:] = (t0, t1, t2)

    def apply_thrust(self, nozzle_thrust_n: np.ndarray, mass_flow_kg_s: float) -> None:
        """Thrust of each nozzle (4,), N (along +x of B), and mass flow, kg/s."""
        self.u.nozzle_thrust[:] = nozzle_thrust_n
        self.u.mass_flow_kg_s = float(mass_flow_kg_s)
        if nozzle_thrust_n.any():
            self.plant.note_thrust(self.k, self.u.nozzle_thrust)

    def apply_dipole_am2(self, m_B_am2: np.ndarray) -> None:
        """Magnetic dipole in ``B``, A·m²."""
        self.u.dipole_B[:] = m_B_am2

    def set_inflation_pressure_pa(self, pressure_pa: float) -> None:
        """Pressure inside the drag device, Pa."""
        self.u.inflation_pa = float(pressure_pa)
