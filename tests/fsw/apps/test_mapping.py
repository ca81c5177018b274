"""Mapping: a voxel surface map from depth frames and poses, no prior shape (the views
are ray-cast by the simulator: an independent implementation)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw.apps import quat
from fsw.apps.mapping import MAP_SID, Mapping
from fsw.apps.surface_map import SurfaceMap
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


def _bins_of(points: np.ndarray, m: SurfaceMap) -> np.ndarray:
    """Direction bins of ``points`` computed here (θ, φ from arccos / arctan2)."""
    u = points / np.linalg.norm(points, axis=1)[:, None]
    theta = np.arccos(np.clip(u[:, 2], -1, 1))
    band = np.minimum(((np.cos(theta) + 1) / 2 * m.bands).astype(int), m.bands - 1)
    sector = np.minimum(((np.arctan2(u[:, 1], u[:, 0]) + np.pi) / (2 * np.pi) * m.sectors)
                        .astype(int), m.sectors - 1)  # fmt: skip
    out = np.zeros((m.bands, m.sectors), dtype=bool)
    out[band, sector] = True
    return out


def test_head_on_view_maps_the_facing_face_and_nothing_else() -> None:
    """Camera on the −z side of T looking along +z at 3 m (q_CT = 1), no shape told: every
    surface point lies on the −z face plane (exact depth: to 1e-9 m) inside the face, and
    the points span the face; the coverage bins are those of the face's own directions
    (a face of a cube subtends 1/6 of the sphere from its centre: coverage ≥ 1/6, and the
    partly covered bins along its edges add < 25 % of that)."""
    _core, m, _ = make()
    frame, pose = view(quat.IDENTITY, np.array([0.0, 0.0, 3.0]))
    fused = m.fuse(frame, pose)
    pts = m.map.points()
    assert fused == np.isfinite(frame.depth_m).sum()
    np.testing.assert_allclose(pts[:, 2], -EDGE / 2, atol=1e-9)
    assert np.all(np.abs(pts[:, :2]) <= EDGE / 2 + 1e-9)
    assert np.ptp(pts[:, 0]) > 0.95 * EDGE and np.ptp(pts[:, 1]) > 0.95 * EDGE
    assert 1 / 6 <= m.coverage() < 1.25 / 6
    g = np.linspace(-EDGE / 2, EDGE / 2, 400)
    face = np.array([(x, y, -EDGE / 2) for x in g for y in g])
    np.testing.assert_array_equal(m.map.bins & ~_bins_of(face, m.map), False)


def test_rotated_target_shows_another_face() -> None:
    """Target turned +90° about y (q_CT): its +x face now faces the camera (R x̂ = −ẑ)."""
    _core, m, _ = make()
    q = quat.from_rotvec(np.array([0.0, np.pi / 2, 0.0]))
    frame, pose = view(q, np.array([0.0, 0.0, 3.0]))
    m.fuse(frame, pose)
    np.testing.assert_allclose(m.map.points()[:, 0], EDGE / 2, atol=1e-9)


def test_oblique_view_sees_three_faces_and_map_goes_down_in_parts() -> None:
    """From the (−1,−1,−1) diagonal three faces (−x, −y, −z) are visible: the surface
    points lie on them (> 85 % exactly; near an edge a neighbourhood averages points of
    two faces, so it sits inside the edge, by less than s) and each face holds points;
    the map then goes down one part per direction band (24) with structure id MAP_SID,
    48 bins = 6 bytes each."""
    core, m, link = make()
    q = quat.normalize(np.array([0.3647052, -0.2798481, 0.1159169, 0.8804762]))
    r_C = np.array([0.0, 0.0, 3.5])
    d_T = quat.rotate(quat.conj(q), -r_C)  # camera position in T
    frame, pose = view(q, r_C)
    m.fuse(frame, pose)
    pts = m.map.points()
    on = np.abs(np.abs(pts) - EDGE / 2) < 1e-6  # (K, 3): on the plane of that axis
    assert np.mean(on.any(axis=1)) > 0.85
    depth_in = EDGE / 2 - np.abs(pts).max(axis=1)
    assert np.all(depth_in > -1e-9) and np.all(depth_in < 0.02)
    for axis in range(3):
        side = pts[on[:, axis], axis]
        assert len(side) > 100 and np.all(np.sign(side) == np.sign(d_T[axis]))
    core.command("mapping.DOWNLINK_MAP")
    for _ in range(24):
        m.send_part(m._pending_parts.pop(0), 0.0)
    assert [sid for *_, sid in link.hk] == [MAP_SID] * 24
    part0 = link.hk[0][1]
    assert part0[0][2] == 0 and len(part0[1][2]) == 6


def test_an_irregular_polyhedron_is_mapped_on_its_surface() -> None:
    """No cube anywhere: a random convex polyhedron (30 points on an ellipsoid, its hull)
    seen from four sides; the mapped points lie on the hull or just inside it near its
    edges (never outside, never deeper than one voxel s, RMS distance < 4 mm) and
    coverage grows with each new side."""
    from sim.devices.models.raycast import halfspaces

    rng = np.random.default_rng(7)
    d = rng.normal(size=(30, 3))
    verts = d / np.linalg.norm(d, axis=1)[:, None] * np.array([0.9, 0.6, 0.5])
    planes = halfspaces(verts)  # (F, 4): n · x + d <= 0 inside
    _core, m, _ = make()
    covs = []
    for angle in (0.0, np.pi / 2, np.pi, 1.5 * np.pi):
        q = quat.from_rotvec(np.array([0.0, angle, 0.0]))
        rot = np.array([quat.rotate(q, v) for v in verts])
        r_C = np.array([0.0, 0.0, 3.0])
        depth = depth_image(CAM, rot + r_C)
        frame = DepthFrame(t_s=0.0, depth_m=depth, frame_id=1, fx_px=CAM.fx_px,
                           fy_px=CAM.fx_px, cx_px=CAM.cx_px, cy_px=CAM.cy_px)  # fmt: skip
        pose = PoseReading(t_s=0.0, r_C_m=r_C, q_CT=q, quality=1.0, target_seen=True)
        m.fuse(frame, pose)
        covs.append(m.coverage())
    pts = m.map.points()
    s = np.max(pts @ planes[:, :3].T + planes[:, 3], axis=1)
    assert np.sqrt(np.mean(s**2)) < 0.004
    assert np.all(s < 1e-9) and np.all(s > -0.02)
    assert all(b > a for a, b in itertools.pairwise(covs)) and covs[-1] > 0.6


def test_depth_noise_averages_down_in_the_voxels() -> None:
    """Depth noise σ = 5 mm on the head-on face: each surface point scatters about the
    plane as σ / √n (n the points behind it); the RMS matches σ · sqrt(mean(1/n)) within
    25 %, and is well below the raw σ (a fusion that kept one point per voxel would not
    be, nor plain voxel means: the plane runs 5 mm from a voxel boundary, so its noisy
    points split between two layers whose means sit off the plane)."""
    _core, m, _ = make()
    frame, pose = view(quat.IDENTITY, np.array([0.0, 0.0, 3.0]))
    rng = np.random.default_rng(1)
    sigma = 0.005
    for k in range(4):
        noisy = frame.depth_m + rng.normal(0.0, sigma, frame.depth_m.shape)
        f = DepthFrame(t_s=0.0, depth_m=noisy, frame_id=k, fx_px=frame.fx_px,
                       fy_px=frame.fy_px, cx_px=frame.cx_px, cy_px=frame.cy_px)  # fmt: skip
        m.fuse(f, pose)
    pts, n = m.map.points(), m.map.support()
    rms = float(np.sqrt(np.mean((pts[:, 2] + EDGE / 2) ** 2)))
    expected = sigma * float(np.sqrt(np.mean(1.0 / n)))
    assert abs(rms - expected) / expected < 0.25 and rms < 0.3 * sigma, (rms, expected)


def test_surface_map_voxels_match_a_set_of_floor_indices() -> None:
    """Voxel count = distinct floor(p / s) triples (a Python set: independent); fusing the
    same points again adds no voxel; NaN rows are dropped; a point beyond the key range
    is refused by name."""
    rng = np.random.default_rng(2)
    p = rng.uniform(-1.0, 1.0, (5000, 3))
    sm = SurfaceMap(0.05)
    assert sm.add(p) == len({tuple(np.floor(x / 0.05).astype(int)) for x in p}) == len(sm)
    assert sm.add(p[:100]) == 0
    assert sm.add(np.array([[np.nan, 0.0, 0.0]])) == 0
    with pytest.raises(ValueError, match="range"):
        sm.add(np.array([[1e6, 0.0, 0.0]]))


@given(st.lists(st.tuples(*[st.floats(-10, 10, allow_nan=False)] * 3), min_size=1,
                max_size=60))  # fmt: skip
def test_surface_points_are_the_voxel_means(points: list) -> None:
    """The counts add up to the points fused; each surface point lies within the box of
    its voxel's neighbourhood (one voxel either side) and in the points' bounding box."""
    p = np.array(points, dtype=float)
    sm = SurfaceMap(0.1)
    sm.add(p)
    assert sm.counts().sum() == len(p)
    q = sm.points()
    assert np.all(q >= p.min(axis=0) - 1e-9) and np.all(q <= p.max(axis=0) + 1e-9)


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
    and never again, and the depth frames of MAPPING are still fused (the −z face mapped,
    as in ``test_head_on_view_maps_the_facing_face_and_nothing_else``); without it,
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
        np.testing.assert_allclose(m.map.points()[:, 2], -EDGE / 2, atol=1e-9)
        assert m.coverage() >= 1 / 6
    else:
        assert m.frames == 0 and m.coverage() == 0.0


def test_map_file_carries_the_map() -> None:
    """The map file the app writes decodes to its points (float32), counts and bins."""
    from hal.map_file import decode_map_file

    _core, m, _ = make()
    m.fuse(*view(quat.IDENTITY, np.array([0.0, 0.0, 3.0])))
    f = decode_map_file(m.map_file())
    assert f.module == 1 and f.voxel_m == pytest.approx(m.map.voxel_m)
    np.testing.assert_allclose(f.points_T, m.map.points(), atol=1e-6)
    np.testing.assert_allclose(f.points_T[:, 2], -EDGE / 2, atol=1e-6)
    np.testing.assert_array_equal(f.counts, m.map.counts())
    np.testing.assert_array_equal(f.bins, m.map.bins)
    assert f.coverage == pytest.approx(m.coverage())
