"""Vision board emulator: when the board has a pose (the lock rule of ``sim.devices.vision``)
on close views of the reference cube, as a module latched on a face has them."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sim.devices.models.raycast import depth_image
from sim.devices.plant import StandalonePlant, cube_vertices
from sim.devices.vision import VisionEmulator, VisionParams

H = 1.15 / 2.0


def camera_at(c_T: np.ndarray, boresight_T: np.ndarray) -> StandalonePlant:
    """The plant seen by a camera at ``c_T`` (target frame) looking along ``boresight_T``."""
    z = boresight_T / np.linalg.norm(boresight_T)
    x = np.cross(z, [0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    R_TC = np.column_stack([x, np.cross(z, x), z])
    R_CT = R_TC.T
    return StandalonePlant(
        target_r_C_m=-R_CT @ c_T, target_q_CT=Rotation.from_matrix(R_CT).as_quat()
    )


def seen_vertices(emu: VisionEmulator) -> int:
    """Vertices the independent ray-cast depth image shows (depth at the vertex's pixel equal
    to the vertex's own z: not hidden behind a face, not out of the image)."""
    cam = emu.p.camera
    depth = depth_image(cam, emu.plant.target_vertices_C_m())
    n = 0
    for v in emu.plant.target_vertices_C_m():
        if v[2] <= 0:
            continue
        col = round(v[0] / v[2] * cam.fx_px + cam.cx_px)
        row = round(v[1] / v[2] * cam.fx_px + cam.cy_px)
        if not (0 <= row < cam.height_px and 0 <= col < cam.width_px):
            continue
        patch = depth[max(row - 1, 0) : row + 2, max(col - 1, 0) : col + 2]
        n += bool(np.any(np.abs(patch - v[2]) < 0.05))  # the vertex or a neighbour pixel
    return n


def test_close_corner_view_has_a_pose_with_the_centre_out_of_view() -> None:
    """10 cm off the −z face, 12.5 cm in from its corner, looking at the corner: the
    target's centre is ~100° off the boresight (the old centre-in-view rule gives no lock),
    but a corner of the face is visible (independent ray-cast) and the face covers a good
    part of the image, which fixes all six degrees of freedom: lock, and the reported
    position is the truth within the (visibility-scaled) noise."""
    c = np.array([H - 0.125, H - 0.125, -H - 0.1])
    plant = camera_at(c, np.array([H, H, -H]) - c)
    emu = VisionEmulator(plant, VisionParams())
    r_true, _ = plant.target_pose_C()
    cos_off = r_true[2] / np.linalg.norm(r_true)
    assert cos_off < 0.0  # the centre is behind the image plane
    assert seen_vertices(emu) >= 1
    fraction, vertices = emu.visible_part()
    assert fraction >= emu.p.pose_min_fraction and vertices >= 1
    pose = emu.pose()
    assert pose.target_seen and 0.0 < pose.quality <= 0.95
    scale = np.sqrt(max(1.0, emu.p.pose_ref_fraction / fraction))
    assert np.all(np.abs(np.array(pose.r_C_m) - r_true) < 6 * emu.p.position_noise_m * scale)


def test_flat_patch_of_one_face_has_no_pose() -> None:
    """5 cm off the centre of the −z face, looking 50° away from its normal: the face fills
    much of the image but no vertex is visible (independent ray-cast) and the centre is out
    of view — a plane patch leaves the in-plane position and the rotation about the normal
    free, so the board has no lock."""
    c = np.array([0.0, 0.0, -H - 0.05])
    a = np.radians(50.0)
    plant = camera_at(c, np.array([0.0, np.sin(a), np.cos(a)]))
    emu = VisionEmulator(plant, VisionParams())
    fraction, vertices = emu.visible_part()
    depth = depth_image(emu.p.camera, plant.target_vertices_C_m())
    assert np.isfinite(depth).mean() == fraction > 0.2
    assert vertices == 0 and seen_vertices(emu) == 0
    pose = emu.pose()
    assert not pose.target_seen and pose.quality == 0.0


def test_far_view_keeps_the_centre_rule() -> None:
    """At 3 m head on (the centre in view) the lock and its quality are as before: 0.95."""
    emu = VisionEmulator(StandalonePlant(target_vertices_T_m=cube_vertices(1.15)))
    pose = emu.pose()
    assert pose.target_seen and pose.quality == 0.95
