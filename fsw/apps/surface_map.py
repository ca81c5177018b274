"""A target-frame surface map without a prior shape: sparse voxels of fused depth points.

Every depth point already taken into the target frame ``T`` (``mapping.fuse``) falls in
the cubic voxel ``floor(p / s)`` of edge ``s`` (``voxel_m``); a voxel keeps the sum and
count of its points. Its surface point is the mean of the points of its 3 × 3 × 3
neighbourhood: the depth noise averages down as ``σ / √n`` (``n`` the neighbourhood's
points, :meth:`SurfaceMap.support`), and a surface that runs along a voxel boundary (its
noisy points split between two layers, each layer's mean pushed off the surface) is not
biased. A plane stays exact; an edge or corner is rounded inward by up to about ``s``.
Storage is sparse: sorted int64 keys ``(i + 2²⁰) · 2⁴² + (j + 2²⁰) · 2²¹ + (k + 2²⁰)``,
so the map grows with the surface seen, not with a bounding volume.

Coverage without a shape: directions from the origin of ``T`` (the target's centre, from
the pose) are binned on the unit sphere in ``bands`` bands of equal ``cos θ`` (θ from +z
of ``T``) × ``sectors`` sectors of equal azimuth — equal solid angle per bin. A bin is
covered when a mapped voxel's point lies in it. For a convex target around its centre
each direction meets the surface once, so the covered fraction is the surface coverage
weighted by solid angle (equal to area weighting on a sphere; on a box it favours the
face centres over the corners by at most the ratio of the extreme ``r² / cos`` factors).
The SITL measures the true, area-weighted coverage against the real surface.
"""

from __future__ import annotations

import numpy as np

_OFF = 1 << 20
_MASK = (1 << 21) - 1


def voxel_keys(points_T: np.ndarray, voxel_m: float) -> np.ndarray:
    """Int64 keys (N,) of the voxels of ``points_T`` (N, 3), metres."""
    idx = np.floor(points_T / voxel_m).astype(np.int64) + _OFF
    if idx.size and (idx.min() < 0 or idx.max() > _MASK):
        raise ValueError(f"point beyond the map's ±{_OFF * voxel_m:g} m range")
    return (idx[:, 0] << 42) | (idx[:, 1] << 21) | idx[:, 2]


class SurfaceMap:
    """Sparse voxel map of the target surface (see the module docstring)."""

    def __init__(self, voxel_m: float = 0.02, bands: int = 24, sectors: int = 48) -> None:
        if not voxel_m > 0.0:
            raise ValueError(f"voxel_m = {voxel_m!r}: must be > 0")
        self.voxel_m = float(voxel_m)
        self.bands, self.sectors = int(bands), int(sectors)
        self._key = np.zeros(0, dtype=np.int64)
        self._sum = np.zeros((0, 3))
        self._n = np.zeros(0, dtype=np.int64)
        self.bins = np.zeros((self.bands, self.sectors), dtype=bool)

    def __len__(self) -> int:
        return len(self._key)

    def add(self, points_T: np.ndarray) -> int:
        """Fuse points (N, 3) in ``T``, metres (non-finite rows dropped); returns the
        number of new voxels."""
        p = np.asarray(points_T, dtype=float).reshape(-1, 3)
        p = p[np.all(np.isfinite(p), axis=1)]
        if not len(p):
            return 0
        keys = voxel_keys(p, self.voxel_m)
        uk, inv = np.unique(keys, return_inverse=True)
        sums = np.zeros((len(uk), 3))
        np.add.at(sums, inv, p)
        counts = np.bincount(inv, minlength=len(uk))
        pos = np.searchsorted(self._key, uk)
        found = pos < len(self._key)
        found[found] = self._key[pos[found]] == uk[found]
        self._sum[pos[found]] += sums[found]
        self._n[pos[found]] += counts[found]
        new = ~found
        if np.any(new):
            self._key = np.insert(self._key, pos[new], uk[new])
            self._sum = np.insert(self._sum, pos[new], sums[new], axis=0)
            self._n = np.insert(self._n, pos[new], counts[new])
        self._mark(sums[new] / counts[new][:, None])
        return int(new.sum())

    def _mark(self, points_T: np.ndarray) -> None:
        r = np.linalg.norm(points_T, axis=1)
        ok = r > 0.0
        if not np.any(ok):
            return
        u = points_T[ok] / r[ok, None]
        band = np.clip(((u[:, 2] + 1.0) * 0.5 * self.bands).astype(int), 0, self.bands - 1)
        az = np.arctan2(u[:, 1], u[:, 0])
        sector = np.clip(((az + np.pi) / (2.0 * np.pi) * self.sectors).astype(int), 0,
                         self.sectors - 1)  # fmt: skip
        self.bins[band, sector] = True

    def _neighbourhood(self) -> tuple[np.ndarray, np.ndarray]:
        """Sum (K, 3) and count (K,) of the points of each voxel's 27-neighbourhood."""
        total = self._sum.copy()
        count = self._n.copy()
        K = len(self._key)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                for dk in (-1, 0, 1):
                    if di == dj == dk == 0:
                        continue
                    nk = self._key + ((di << 42) + (dj << 21) + dk)
                    pos = np.minimum(np.searchsorted(self._key, nk), K - 1)
                    hit = self._key[pos] == nk
                    total[hit] += self._sum[pos[hit]]
                    count[hit] += self._n[pos[hit]]
        return total, count

    def points(self) -> np.ndarray:
        """Surface points (K, 3) in ``T``: each voxel's neighbourhood mean (docstring)."""
        if not len(self._n):
            return np.zeros((0, 3))
        total, count = self._neighbourhood()
        return total / count[:, None]

    def support(self) -> np.ndarray:
        """Points behind each surface point (K,): its neighbourhood's count."""
        return self._neighbourhood()[1] if len(self._n) else np.zeros(0, dtype=np.int64)

    def counts(self) -> np.ndarray:
        """Points fused into each voxel (K,), in the order of :meth:`points`."""
        return self._n.copy()

    def coverage(self) -> float:
        """Fraction of the equal-solid-angle direction bins holding a surface point."""
        return float(self.bins.mean())

    def band_bits(self, band: int) -> bytes:
        """One band of direction bins as packed bits (``sectors`` bits, MSB first)."""
        return np.packbits(self.bins[band]).tobytes()
