"""The scratch rows of ``sim.physics.scratch`` are disjoint and inside ``WORK_ROWS``: no
two owners write the same row (a caller's rotation matrix cannot be clobbered by a
callee's)."""

from __future__ import annotations

from sim.physics import scratch


def blocks(names: dict[str, int]) -> list[tuple[str, int, int]]:
    """(name, first row, rows) of every W block: a name ending in ``_R``/``_R_TB`` is a
    rotation matrix (3 rows), any other one vector (1 row)."""
    out = []
    for name, row in names.items():
        if name == "WORK_ROWS" or name.startswith("WM_") or not name.isupper():
            continue
        out.append((name, row, 3 if name.endswith(("_R", "_R_TB")) else 1))
    return out


def overlaps(bl: list[tuple[str, int, int]]) -> list[tuple[str, str]]:
    taken: dict[int, str] = {}
    clash = []
    for name, first, rows in bl:
        for r in range(first, first + rows):
            if r in taken:
                clash.append((taken[r], name))
            taken[r] = name
    return clash


def _names() -> dict[str, int]:
    return {k: v for k, v in vars(scratch).items() if isinstance(v, int)}


def test_scratch_blocks_are_disjoint_and_in_range() -> None:
    bl = blocks(_names())
    assert len(bl) >= 30
    assert not overlaps(bl)
    assert max(first + rows for _, first, rows in bl) <= scratch.WORK_ROWS


def test_the_check_sees_an_overlap() -> None:
    bad = {**_names(), "GRIP_W_B": scratch.GRIP_R + 1}  # inside GRIP_R's 3 rows
    assert ("GRIP_R", "GRIP_W_B") in overlaps(blocks(bad))
