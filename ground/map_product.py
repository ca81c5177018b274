"""A downlinked map file → point cloud and mesh (PLY) and a coverage report.

The mesh is the convex hull of the surface points (``scipy.spatial.ConvexHull``), each
triangle wound counter-clockwise seen from outside (normal away from the points'
centroid). It is exact for a convex target and a hull, not the surface, for a concave
one. PLY files are ASCII 1.0: the cloud carries ``x y z`` (m, target frame) and
``count`` (points fused in the voxel); the mesh its vertices and triangles.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hal.map_file import MapFile, MapFileError, decode_map_file


def load_map(path: Path) -> tuple[Path, MapFile]:
    """The map file at ``path``, or the newest ``*.bmap`` in the folder ``path``.

    Raises ValueError (MapFileError) or FileNotFoundError naming the problem."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.bmap"), key=lambda p: p.stat().st_mtime)
        if not files:
            raise FileNotFoundError(f"no *.bmap map file in folder {path}")
        path = files[-1]
    if not path.is_file():
        raise FileNotFoundError(f"map file {path} does not exist")
    try:
        return path, decode_map_file(path.read_bytes())
    except MapFileError as error:
        raise MapFileError(f"{path}: {error}") from None


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and outward triangles (F, 3) of the convex hull of ``points``."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 4:
        raise MapFileError(f"{len(points)} surface points: a mesh needs at least 4")
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        raise MapFileError(
            f"the surface points span no volume: {str(error).splitlines()[0]}"
        ) from None
    used = np.unique(hull.simplices)
    remap = np.full(len(points), -1)
    remap[used] = np.arange(len(used))
    verts = points[used]
    faces = remap[hull.simplices]
    a, b, c = (verts[faces[:, i]] for i in range(3))
    outward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - verts.mean(axis=0)) > 0
    faces[~outward] = faces[~outward][:, [0, 2, 1]]
    return verts, faces


def write_cloud_ply(path: Path, m: MapFile) -> None:
    head = (
        f"ply\nformat ascii 1.0\ncomment bolas map module {m.module} t {m.t_s:.3f} s\n"
        f"element vertex {len(m.points_T)}\nproperty float x\nproperty float y\n"
        "property float z\nproperty uint count\nend_header\n"
    )
    rows = "".join(
        f"{x:.5f} {y:.5f} {z:.5f} {n}\n" for (x, y, z), n in zip(m.points_T, m.counts, strict=True)
    )
    Path(path).write_text(head + rows)


def write_mesh_ply(path: Path, verts: np.ndarray, faces: np.ndarray) -> None:
    head = (
        f"ply\nformat ascii 1.0\nelement vertex {len(verts)}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {len(faces)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    v = "".join(f"{x:.5f} {y:.5f} {z:.5f}\n" for x, y, z in verts)
    f = "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)
    Path(path).write_text(head + v + f)


def mesh_area_volume(verts: np.ndarray, faces: np.ndarray) -> tuple[float, float]:
    """Surface area (m²) and enclosed volume (m³, divergence theorem) of a closed mesh."""
    a, b, c = (verts[faces[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    area = 0.5 * float(np.linalg.norm(cross, axis=1).sum())
    volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0
    return area, volume


def coverage_report(m: MapFile) -> dict[str, Any]:
    """Coverage of the direction bins overall and per band (equal solid angle each)."""
    per_band = m.bins.mean(axis=1) if m.bins.size else np.zeros(0)
    lo = m.points_T.min(axis=0) if len(m.points_T) else np.zeros(3)
    hi = m.points_T.max(axis=0) if len(m.points_T) else np.zeros(3)
    return {
        "coverage": m.coverage,
        "bins": f"{int(m.bins.sum())} of {m.bins.size}",
        "bands_empty": int((per_band == 0).sum()),
        "band_coverage": [round(float(c), 3) for c in per_band],
        "extent_m": [round(float(e), 4) for e in hi - lo],
    }


def map_product(path: Path, out_dir: Path | None) -> dict[str, Any]:
    """Read a map, write ``<stem>_cloud.ply`` and ``<stem>_mesh.ply``; the summary.

    A valid map with fewer than 4 points or all in a plane has no hull: ``mesh`` then says
    why and no mesh file is written (the map is not bad input)."""
    src, m = load_map(path)
    out_dir = src.parent if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cloud = out_dir / f"{src.stem}_cloud.ply"
    write_cloud_ply(cloud, m)
    mesh: dict[str, Any] = {"ply": None}
    try:
        verts, faces = hull_mesh(m.points_T)
    except MapFileError as error:  # a valid map too small or flat for a hull
        mesh["none_because"] = str(error)
    else:
        area_m2, volume_m3 = mesh_area_volume(verts, faces)
        mesh_path = out_dir / f"{src.stem}_mesh.ply"
        write_mesh_ply(mesh_path, verts, faces)
        mesh = {"ply": str(mesh_path), "vertices": len(verts), "triangles": len(faces),
                "area_m2": area_m2, "volume_m3": volume_m3}  # fmt: skip
    return {
        "ok": True,
        "file": str(src),
        "module": m.module,
        "t_s": m.t_s,
        "voxel_m": round(m.voxel_m, 6),
        "points": len(m.points_T),
        "fused_points": int(m.counts.sum()),
        **coverage_report(m),
        "mesh": mesh,
        "cloud_ply": str(cloud),
    }
