"""What lies under the skin of a mock body: vessel strength for palpation (thesis 3.2.2, method 2)."""

from __future__ import annotations

import numpy as np

__all__ = ["VesselMap"]


class VesselMap:
    """Vessel strength below the skin: Gaussian tubes of width ``width_m`` around centrelines.

    ``m(uv) = min(1, Σ_k a_k exp(−d_k(uv)² / (2 w²)))`` with ``d_k`` the distance to polyline ``k``
    (``centrelines_uv``: list of ``(P_k, 2)`` body coordinates, m) and ``a_k`` its ``strengths``;
    where two vessels meet (a bifurcation) the map is densest.

    Args:
        centrelines_uv: vessel centrelines, each a list of ≥ 2 ``[u, v]`` points in metres.
        strengths: one amplitude per centreline.
        width_m: tube half-width (Gaussian sigma), metres.
        noise: std of a palpation's measurement noise.
    """

    def __init__(self, *, centrelines_uv, strengths, width_m: float = 0.006, noise: float = 0.05):
        self.centrelines = [np.asarray(c, dtype=float) for c in centrelines_uv]
        self.strengths = np.asarray(strengths, dtype=float)
        if any(c.ndim != 2 or c.shape[1] != 2 or len(c) < 2 for c in self.centrelines):
            raise ValueError("centrelines_uv must be polylines of at least 2 [u, v] points")
        if self.strengths.shape != (len(self.centrelines),) or width_m <= 0 or noise < 0:
            raise ValueError("strengths needs one value per centreline, width_m > 0 and noise >= 0")
        self.width = float(width_m)
        self.noise = float(noise)

    def strength(self, uv: np.ndarray) -> np.ndarray:
        """Noise-free vessel strength ``(M,)`` in [0, 1] at ``uv`` ``(M, 2)``."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        total = np.zeros(len(uv))
        for line, amplitude in zip(self.centrelines, self.strengths):
            a, ab = line[:-1], np.diff(line, axis=0)
            t = np.clip(((uv[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
            d2 = ((uv[:, None] - a - t[..., None] * ab) ** 2).sum(-1).min(axis=1)
            total += amplitude * np.exp(-d2 / (2 * self.width**2))
        return np.minimum(total, 1.0)

    def palpate(self, uv: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy palpation readings ``(M,)`` at ``uv`` ``(M, 2)``."""
        s = self.strength(uv)
        return s + self.noise * rng.standard_normal(s.shape)
