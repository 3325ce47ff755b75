"""Soft-body surfaces for the kinematic mock: flat gel block, leg-like cylinder, inguinal-fold saddle.

Each surface is a height field ``z = h(u, v)`` in a body frame whose axes are the robot base axes
and whose origin is ``origin_m`` in the base frame; ``(u, v)`` are metres along base x and y.
The body occupies ``z <= h``. Outward normals point out of the body (towards the probe).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Surface", "FlatBlock", "Cylinder", "Saddle"]


def _as_points(x: np.ndarray, width: int, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got {x.shape}")
    return x


class Surface(ABC):
    """Height-field body surface placed in the robot base frame.

    Args:
        origin_m: body-frame origin in the base frame, ``(3,)`` metres (the surface apex / centre).
        half_extent_m: half sizes ``(2,)`` of the body's top face along u and v, metres; there is no
            body (and no contact) outside it.
        landmarks_uv: named anatomical landmarks in body coordinates, e.g. ``{"start": [u, v],
            "goal": [u, v]}`` metres; trajectory sources use ``start`` and ``goal``.
    """

    def __init__(self, *, origin_m, half_extent_m, landmarks_uv: dict):
        self.origin = np.asarray(origin_m, dtype=float)
        self.half_extent = np.asarray(half_extent_m, dtype=float)
        if self.origin.shape != (3,) or self.half_extent.shape != (2,) or np.any(self.half_extent <= 0):
            raise ValueError("origin_m must have 3 entries and half_extent_m 2 positive entries (metres)")
        self.landmarks = {k: np.asarray(v, dtype=float) for k, v in dict(landmarks_uv).items()}
        if not {"start", "goal"} <= self.landmarks.keys() or any(v.shape != (2,) for v in self.landmarks.values()):
            raise ValueError("landmarks_uv must map at least 'start' and 'goal' to [u, v] in metres")

    @abstractmethod
    def height(self, uv: np.ndarray) -> np.ndarray:
        """Surface height ``h`` ``(...,)`` metres above the body origin at body coordinates ``uv`` ``(..., 2)``."""

    @abstractmethod
    def gradient(self, uv: np.ndarray) -> np.ndarray:
        """Height gradient ``(∂h/∂u, ∂h/∂v)`` ``(..., 2)`` at ``uv`` ``(..., 2)``."""

    def inside(self, uv: np.ndarray) -> np.ndarray:
        """Boolean ``(...,)``: whether ``uv`` ``(..., 2)`` lies on the body's top face."""
        return np.all(np.abs(_as_points(uv, 2, "uv")) <= self.half_extent, axis=-1)

    def point(self, uv: np.ndarray) -> np.ndarray:
        """Surface points ``(..., 3)`` in the base frame, metres, at body coordinates ``uv`` ``(..., 2)``."""
        uv = _as_points(uv, 2, "uv")
        return self.origin + np.concatenate((uv, self.height(uv)[..., None]), axis=-1)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        """Outward unit normals ``(..., 3)`` at body coordinates ``uv`` ``(..., 2)``."""
        g = self.gradient(_as_points(uv, 2, "uv"))
        n = np.concatenate((-g, np.ones(g.shape[:-1] + (1,))), axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def penetration(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Penetration depth ``(...,)`` metres (> 0 inside the body, −inf off the body) and outward
        normal ``(..., 3)`` below each point ``(..., 3)`` in the base frame.

        Depth is the distance to the tangent plane at the point's vertical projection,
        ``(h − z) n_z``, exact for the plane and second order in depth × curvature otherwise.
        """
        local = _as_points(points, 3, "points") - self.origin
        uv = local[..., :2]
        n = self.normal(uv)
        depth = (self.height(uv) - local[..., 2]) * n[..., 2]
        return np.where(self.inside(uv), depth, -np.inf), n


class FlatBlock(Surface):
    """Flat gel block: ``h = 0``."""

    def height(self, uv: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(uv)[:-1])

    def gradient(self, uv: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(uv))


class Cylinder(Surface):
    """Leg-like cylinder of radius ``radius_m`` with its axis along u: ``h = √(R² − v²) − R``.

    ``half_extent_m[1]`` must be below the radius (the flanks are not reachable from above).
    """

    def __init__(self, *, radius_m: float, **kwargs):
        super().__init__(**kwargs)
        if not 0 < self.half_extent[1] < radius_m:
            raise ValueError(f"half_extent_m[1] must be in (0, radius_m={radius_m}), got {self.half_extent[1]}")
        self.radius = float(radius_m)

    def height(self, uv: np.ndarray) -> np.ndarray:
        v = np.clip(np.asarray(uv)[..., 1], -self.half_extent[1], self.half_extent[1])
        return np.sqrt(self.radius**2 - v**2) - self.radius

    def gradient(self, uv: np.ndarray) -> np.ndarray:
        v = np.clip(np.asarray(uv)[..., 1], -self.half_extent[1], self.half_extent[1])
        return np.stack((np.zeros_like(v), -v / np.sqrt(self.radius**2 - v**2)), axis=-1)


class Saddle(Surface):
    """Inguinal-fold-like saddle: a crease along v (concave, radius ``valley_radius_m`` across it)
    between two convex bulges (radius ``ridge_radius_m`` along it):
    ``h = u² / (2 R_valley) − v² / (2 R_ridge)``."""

    def __init__(self, *, valley_radius_m: float, ridge_radius_m: float, **kwargs):
        super().__init__(**kwargs)
        if valley_radius_m <= 0 or ridge_radius_m <= 0:
            raise ValueError("valley_radius_m and ridge_radius_m must be positive (metres)")
        self.valley_radius = float(valley_radius_m)
        self.ridge_radius = float(ridge_radius_m)

    def height(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv)
        return uv[..., 0] ** 2 / (2 * self.valley_radius) - uv[..., 1] ** 2 / (2 * self.ridge_radius)

    def gradient(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv)
        return np.stack((uv[..., 0] / self.valley_radius, -uv[..., 1] / self.ridge_radius), axis=-1)
