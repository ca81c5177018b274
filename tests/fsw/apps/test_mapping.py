"""Mapping: per-face coverage of the reference cube from known views."""

from __future__ import annotations

import numpy as np
import pytest

from fsw.apps import quat
from fsw.apps.mapping import MAP_SID, Mapping, mark_cube_faces
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from hal.devices.vision import DepthFrame, PoseReading
from sim.devices.models.raycast import CameraParams, depth_image
from sim.devices.plant import cube_vertices
from tests.fsw.apps.fakes import FakeLink

EDGE = 1.15
CAM = CameraParams(width_px=160, height_px=120, hfov_deg=60.0)


def view(q_CT: np.ndarray, r_C: np.ndarray) -> tuple[DepthFrame, PoseReading]:
    """Depth frame of the cube ray-cast by the simulator (an independent implementation)."""
    rot = np.array([quat.rotate(q_CT, v) for v in cube_vertices(EDGE)])
    depth = depth_image(CAM, rot + r_C)
    frame = DepthFrame(
        t_s=0.0, depth_m=depth, frame_id=1, fx_px=CAM.fx_px, fy_px=CAM.fx_px,
        cx_px=CAM.cx_px, cy_px=CAM.cy_px,
    )  # fmt: skip
    pose = PoseReading(t_s=0.0, r_C_m=r_C, q_CT=q_CT, quality=1.0, target_seen=True)
    return frame, pose


def make() -> tuple[FlightCore, Mapping, FakeLink]:
    core = FlightCore({"module_id": 1})
    link = FakeLink()
    return core, core.add_component(Mapping(core, None, link)), link


def test_head_on_view_covers_exactly_the_facing_face() -> None:
    """Camera on the −z side of T looking along +z at 3 m (q_CT = 1): only face 5 (−z) is
    visible and, at 160×120 px, every one of its 8×8 cells is hit: coverage 1/6."""
    _core, m, _ = make()
    frame, pose = view(quat.IDENTITY, np.array([0.0, 0.0, 3.0]))
    hits = m.fuse(frame, pose)
    per_face = m.cells.mean(axis=(1, 2))
    np.testing.assert_array_equal(per_face, [0, 0, 0, 0, 0, 1])
    assert m.coverage() == pytest.approx(1 / 6)
    assert hits == np.isfinite(frame.depth_m).sum()


def test_rotated_target_shows_another_face() -> None:
    """Target turned +90° about y (q_CT): its +x face now faces the camera (R x̂ = −ẑ)."""
    _core, m, _ = make()
    q = quat.from_rotvec(np.array([0.0, np.pi / 2, 0.0]))
    frame, pose = view(q, np.array([0.0, 0.0, 3.0]))
    m.fuse(frame, pose)
    assert m.cells.mean(axis=(1, 2)).tolist() == [1.0, 0, 0, 0, 0, 0]


def test_oblique_view_sees_three_faces_and_map_goes_down_in_parts() -> None:
    """From the (−1,−1,−1) diagonal three faces (−x, −y, −z) are visible, none fully
    hidden; the map then goes down one part per face with structure id MAP_SID."""
    core, m, link = make()
    q = quat.normalize(np.array([0.3647052, -0.2798481, 0.1159169, 0.8804762]))
    r_C = np.array([0.0, 0.0, 3.5])
    d_T = quat.rotate(quat.conj(q), -r_C)  # camera position in T
    expected = {1 if d_T[0] < 0 else 0, 3 if d_T[1] < 0 else 2, 5 if d_T[2] < 0 else 4}
    frame, pose = view(q, r_C)
    m.fuse(frame, pose)
    seen = {i for i, c in enumerate(m.cells.mean(axis=(1, 2))) if c > 0}
    assert seen == expected
    core.command("mapping.DOWNLINK_MAP")
    for _ in range(6):
        m.send_part(m._pending_parts.pop(0), 0.0)
    assert [sid for *_, sid in link.hk] == [MAP_SID] * 6
    face0 = link.hk[0][1]
    assert face0[0][2] == 0 and len(face0[1][2]) == 8  # 64 cells -> 8 bytes


def test_points_off_the_surface_mark_nothing() -> None:
    """Points at the centre or beyond the tolerance of a face plane are not surface."""
    cells = np.zeros((6, 4, 4), dtype=bool)
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.7], [0.2, 0.1, EDGE / 2 + 0.1]])
    assert mark_cube_faces(cells, pts, EDGE, 0.03) == 0 and not cells.any()


class _LatchedBoard:
    """A vision board with one lock, then none (``locks`` poses), always a depth frame of the
    cube seen head on from 3 m on its −z side (``view``)."""

    def __init__(self, core: FlightCore, locks: int) -> None:
        self.core, self.locks = core, locks
        self.frame, self.truth = view(quat.IDENTITY, np.array([0.0, 0.0, 3.0]))
        self.poses = 0

    def read_pose(self) -> PoseReading:
        t = self.core.clock.now_ns() * 1e-9
        self.poses += 1
        if self.poses > self.locks:
            return PoseReading(t_s=t, valid=False, target_seen=False)
        return PoseReading(t_s=t, r_C_m=self.truth.r_C_m, q_CT=self.truth.q_CT, quality=0.9,
                           target_seen=True)  # fmt: skip

    def read_depth_frame(self) -> DepthFrame:
        f = self.frame
        return DepthFrame(t_s=self.core.clock.now_ns() * 1e-9, depth_m=f.depth_m, frame_id=1,
                          fx_px=f.fx_px, fy_px=f.fy_px, cx_px=f.cx_px, cy_px=f.cy_px)  # fmt: skip


@pytest.mark.parametrize("fixed", [True, False])
def test_latched_pose_stands_for_later_frames(fixed: bool) -> None:
    """Latched, the module moves with the target, so the relative pose read once in
    LATCHED is the pose of every later frame (LATCHED_POSE_FIXED): the board locks once
    and never again, and the depth frames of MAPPING are still fused (face 5 mapped, as
    the head-on view of ``test_head_on_view_covers_exactly_the_facing_face``); without it,
    no frame has a fresh pose and the map stays empty."""
    from tests.fsw.apps.fakes import force_mode, step_core

    core = FlightCore({"module_id": 1})
    board = _LatchedBoard(core, locks=1)
    m = core.add_component(Mapping(core, board, FakeLink()))  # type: ignore[arg-type]
    core.scheduler.add_task("mapping", m.step, "medium")
    core.parameters.set("mapping.LATCHED_POSE_FIXED", fixed)
    core.start()
    force_mode(core, Mode.LATCHED)
    step_core(core, 100)  # 2 s: the one lock, read on entering LATCHED, is then stale
    assert m.latched_pose is not None
    force_mode(core, Mode.MAPPING)
    step_core(core, 50 * 25)  # 25 s: depth frames at 0, 10, 20 s, the pose then 5+ s old
    assert board.poses > 1  # it tried for a fresh pose
    if fixed:
        assert m.frames >= 2
        assert m.cells.mean(axis=(1, 2))[5] == 1.0 and m.coverage() == pytest.approx(1 / 6)
    else:
        assert m.frames == 0 and m.coverage() == 0.0
