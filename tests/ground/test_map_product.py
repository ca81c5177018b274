"""Map file format and ``bolas ground map``: round trip, mesh against closed forms, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bolas.cli import main
from fsw.apps.surface_map import SurfaceMap
from hal.map_file import MapFile, MapFileError, decode_map_file, encode_map_file


def _cube_map(edge_m: float = 1.0, n_side: int = 11) -> MapFile:
    """Points on the faces of a cube of edge ``edge_m`` centred on the origin."""
    g = np.linspace(-edge_m / 2, edge_m / 2, n_side)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    h = np.full_like(u, edge_m / 2)
    faces = [np.c_[s * h, u, v] for s in (1, -1)]
    faces += [np.c_[u, s * h, v] for s in (1, -1)] + [np.c_[u, v, s * h] for s in (1, -1)]
    pts = np.unique(np.round(np.vstack(faces), 9), axis=0)
    bins = np.zeros((4, 8), dtype=bool)
    bins[:2] = True
    return MapFile(1, 0.02, 10.0, pts, np.arange(len(pts)) % 7 + 1, bins)


def test_round_trip_from_surface_map() -> None:
    sm = SurfaceMap(0.02, 24, 48)
    rng = np.random.default_rng(3)
    sm.add(rng.normal(size=(5000, 3)) * 0.3)
    m = MapFile(3, sm.voxel_m, 5.0, sm.points(), sm.counts(), sm.bins)
    back = decode_map_file(encode_map_file(m))
    assert back.module == 3 and back.coverage == pytest.approx(sm.coverage())
    np.testing.assert_allclose(back.points_T, sm.points(), atol=1e-6)  # float32 in the file
    np.testing.assert_array_equal(back.counts, sm.counts())


@settings(max_examples=500, derandomize=True, deadline=None)
@given(st.binary(max_size=200))
def test_garbage_is_a_map_file_error(data: bytes) -> None:
    with pytest.raises(MapFileError):
        decode_map_file(data)


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.integers(0, 10**9), st.integers(1, 255))
def test_any_changed_byte_is_caught(pos: int, flip: int) -> None:
    good = bytearray(encode_map_file(_cube_map(n_side=3)))
    good[pos % len(good)] ^= flip
    with pytest.raises(MapFileError):
        decode_map_file(bytes(good))


def test_cli_map_cube_mesh_matches_closed_form(tmp_path: Path, capsys) -> None:
    """Hull of a 1.2 m cube's surface points: volume edge³, area 6 edge², 12 triangles."""
    f = tmp_path / "map_m1.bmap"
    f.write_bytes(encode_map_file(_cube_map(1.2)))
    assert main(["ground", "map", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mesh"]["volume_m3"] == pytest.approx(1.2**3, rel=1e-5)
    assert out["mesh"]["area_m2"] == pytest.approx(6 * 1.2**2, rel=1e-5)
    assert out["coverage"] == 0.5 and out["bands_empty"] == 2
    mesh = Path(out["mesh"]["ply"]).read_text().splitlines()
    assert "element vertex 8" in mesh  # coplanar points dropped: the cube's corners
    cloud = Path(out["cloud_ply"]).read_text().splitlines()
    assert f"element vertex {out['points']}" in cloud
    assert len(cloud) == cloud.index("end_header") + 1 + out["points"]


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"\x00" * 10, "shorter"),
        (b"NOTAMAPFILE" + b"\x00" * 40, "magic"),
        (None, "CRC-32"),
        (None, "does not exist"),
    ],
)
def test_cli_map_bad_input_exits_2(tmp_path: Path, capsys, content, needle) -> None:
    f = tmp_path / "bad.bmap"
    if needle == "CRC-32":
        b = bytearray(encode_map_file(_cube_map(n_side=3)))
        b[40] ^= 0xFF
        f.write_bytes(bytes(b))
    elif content is not None:
        f.write_bytes(content)
    assert main(["ground", "map", str(f)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_cli_map_flat_or_empty_map_has_no_mesh(tmp_path: Path, capsys) -> None:
    """A valid map whose points are in one plane, or empty, is shown without a mesh."""
    m = _cube_map(n_side=3)
    flat = MapFile(1, 0.02, 0.0, m.points_T * [1, 1, 0], m.counts, m.bins)
    empty = MapFile(1, 0.02, 0.0, np.zeros((0, 3)), np.zeros(0), m.bins)
    for name, mf, why in (("flat", flat, "no volume"), ("empty", empty, "0 surface points")):
        (tmp_path / f"{name}.bmap").write_bytes(encode_map_file(mf))
        assert main(["ground", "map", str(tmp_path / f"{name}.bmap"), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["mesh"]["ply"] is None and why in out["mesh"]["none_because"]
        assert not (tmp_path / f"{name}_mesh.ply").exists()
