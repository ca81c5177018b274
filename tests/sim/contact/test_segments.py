"""Segment–segment closest points vs an independent enumeration, and the self-contact
broad phase vs brute force."""

from __future__ import annotations

import numpy as np

from sim.physics.contact.segments import segment_vs_segment, self_contact_candidates


def _reference(p0, p1, q0, q1):
    """min over s, t in [0, 1] of |P(s) - Q(t)|: interior stationary point if feasible,
    else the minimum over the four boundary edges of the (s, t) square (convex QP)."""
    out = []
    for a0, a1, b0, b1 in zip(p0, p1, q0, q1, strict=True):
        d1, d2, r = a1 - a0, b1 - b0, a0 - b0
        cands = []
        m = np.array([[d1 @ d1, -d1 @ d2], [-d1 @ d2, d2 @ d2]])
        if abs(np.linalg.det(m)) > 1e-12:
            s, t = np.linalg.solve(m, [-d1 @ r, d2 @ r])
            if 0 <= s <= 1 and 0 <= t <= 1:
                cands.append(np.linalg.norm(r + s * d1 - t * d2))
        for s in (0.0, 1.0):
            t = np.clip((d2 @ (r + s * d1)) / (d2 @ d2), 0, 1)
            cands.append(np.linalg.norm(r + s * d1 - t * d2))
        for t in (0.0, 1.0):
            s = np.clip(-(d1 @ (r - t * d2)) / (d1 @ d1), 0, 1)
            cands.append(np.linalg.norm(r + s * d1 - t * d2))
        out.append(min(cands))
    return np.array(out)


def test_segment_distance_matches_enumeration() -> None:
    """2,000 random pairs (incl. parallel ones): distance equals the QP enumeration."""
    rng = np.random.default_rng(5)
    p0, p1, q0, q1 = (rng.normal(size=(2000, 3)) for _ in range(4))
    q1[:200] = q0[:200] + (p1[:200] - p0[:200]) * 0.7  # parallel pairs
    s, t, d, cp, cq = segment_vs_segment(p0, p1, q0, q1)
    np.testing.assert_allclose(d, _reference(p0, p1, q0, q1), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(cp - cq, axis=1), d, atol=1e-12)
    assert np.all((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))


def test_self_contact_broad_phase_is_exact() -> None:
    """A random-walk tether: every non-adjacent pair closer than reach is a candidate."""
    rng = np.random.default_rng(6)
    pos = np.cumsum(rng.normal(scale=0.05, size=(60, 3)), axis=0)
    seg = np.stack([np.arange(59), np.arange(1, 60)], axis=1)
    reach = 0.02
    pairs = {tuple(p) for p in self_contact_candidates(pos, seg, reach)}
    i, j = np.triu_indices(len(seg), k=2)
    _, _, d, _, _ = segment_vs_segment(
        pos[seg[i, 0]], pos[seg[i, 1]], pos[seg[j, 0]], pos[seg[j, 1]]
    )
    close = {(int(a), int(b)) for a, b, dd in zip(i, j, d, strict=True) if dd < reach}
    assert close and close <= pairs
    assert len(pairs) < len(i)  # it culls


def test_self_contact_forces_closed_form_and_conservation() -> None:
    """Two crossing perpendicular segments overlapping by delta at their midpoints: each node
    gets K delta^1.5 / 2 along the common normal (closed form); on random tangles the forces
    sum to zero and have zero total moment (momentum conservation)."""
    from sim.physics.contact.params import ContactParams
    from sim.physics.contact.segments import self_contact_forces_kernel

    prm = ContactParams(d_c=0.0)
    r = 0.0005
    gap = 0.0008  # axes 0.8 mm apart: overlap 0.2 mm
    pos = np.array([[-0.05, 0, 0], [0.05, 0, 0], [0, -0.05, gap], [0, 0.05, gap]], float)
    seg = np.array([[0, 1], [2, 3]])
    f = np.zeros((4, 3))
    k = self_contact_forces_kernel(pos, np.zeros((4, 3)), seg, np.array([[0, 1]]), r, prm, f)
    assert k == 1
    fz = prm.K * (2 * r - gap) ** 1.5 / 2
    np.testing.assert_allclose(f, [[0, 0, -fz], [0, 0, -fz], [0, 0, fz], [0, 0, fz]], atol=1e-15)

    rng = np.random.default_rng(8)
    pos = np.cumsum(rng.normal(scale=0.002, size=(80, 3)), axis=0)
    vel = rng.normal(size=(80, 3))
    seg = np.stack([np.arange(79), np.arange(1, 80)], axis=1)
    pairs = self_contact_candidates(pos, seg, 2 * r)
    f = np.zeros((80, 3))
    k = self_contact_forces_kernel(pos, vel, seg, pairs, r, ContactParams(), f)
    assert k > 0
    scale = np.abs(f).max()
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(np.cross(pos, f).sum(axis=0), 0.0, atol=1e-12 * scale)
