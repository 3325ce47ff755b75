"""Soft-body surfaces for the kinematic mock: flat gel block, leg-like cylinder, inguinal-fold saddle.

Each surface is a height field ``z = h(u, v)`` in a body frame whose axes are the robot base axes
and whose origin is ``origin_m`` in the base frame; ``(u, v)`` are metres along base x and y.
The body occupies ``z <= h``. Outward normals point out of the body (towards the probe).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from usflow.robot.anatomy import VesselMap

__all__ = ["Surface", "FlatBlock", "Cylinder", "Saddle"]


def _as_points(x: np.ndarray, width: int, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got {x.shape}")
    return x


class Surface(ABC):
    """Height-field body surface placed in the robot base frame.

    Args:
        name: short name used in tables and file names (e.g. "saddle").
        origin_m: body-frame origin in the base frame, ``(3,)`` metres (the surface apex / centre).
        half_extent_m: half sizes ``(2,)`` of the body's top face along u and v, metres; there is no
            body (and no contact) outside it.
        landmarks_uv: named anatomical landmarks in body coordinates, e.g. ``{"start": [u, v],
            "goal": [u, v]}`` metres; trajectory sources use ``start`` and ``goal``.
        vessels: the vessels under the skin, for palpation (optional).
    """

    def __init__(self, *, name: str, origin_m, half_extent_m, landmarks_uv: dict, vessels: VesselMap | None = None):
        self.name = str(name)
        self.vessels = vessels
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

    def landmark_line(self, n: int) -> np.ndarray:
        """``n`` ≥ 2 body coordinates ``(n, 2)`` evenly spaced from landmark ``start`` to ``goal``."""
        if n < 2:
            raise ValueError(f"n must be at least 2, got {n}")
        return np.linspace(self.landmarks["start"], self.landmarks["goal"], n)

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
        normal ``(..., 3)`` of the surface point nearest to each point ``(..., 3)`` (base frame).

        One foot-point step: the normal ``n₀`` below the point gives the depth ``δ₀ = (h − z) n₀_z``
        to the tangent plane and the foot ``uv + δ₀ n₀_uv``, where normal and depth are evaluated
        again. Exact for the plane; the error is third order in depth × curvature otherwise.
        """
        local = _as_points(points, 3, "points") - self.origin
        uv = local[..., :2]
        n0 = self.normal(uv)
        foot = uv + ((self.height(uv) - local[..., 2]) * n0[..., 2])[..., None] * n0[..., :2]
        n = self.normal(foot)
        depth = np.sum((np.concatenate((foot, self.height(foot)[..., None]), axis=-1) - local) * n, axis=-1)
        return np.where(self.inside(uv) & self.inside(foot), depth, -np.inf), n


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
    """Inguinal-fold-like saddle: a crease along v between two flanks rising with slope
    ``fold_slope`` (rounded at the bottom over ``crease_radius_m``), crossed by a convex ridge along v
    (radius ``ridge_radius_m``): ``h = s (√(u² + c²) − c) − v² / (2 R_ridge)``. Near the crease the
    surface is concave across it and convex along it (negative Gaussian curvature), and the normal
    swings by ``2 atan(s)`` within a few ``c`` of it."""

    def __init__(self, *, fold_slope: float, crease_radius_m: float, ridge_radius_m: float, **kwargs):
        super().__init__(**kwargs)
        if fold_slope <= 0 or crease_radius_m <= 0 or ridge_radius_m <= 0:
            raise ValueError("fold_slope, crease_radius_m and ridge_radius_m must be positive")
        self.slope, self.crease, self.ridge_radius = float(fold_slope), float(crease_radius_m), float(ridge_radius_m)

    def height(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv)
        fold = self.slope * (np.sqrt(uv[..., 0] ** 2 + self.crease**2) - self.crease)
        return fold - uv[..., 1] ** 2 / (2 * self.ridge_radius)

    def gradient(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv)
        du = self.slope * uv[..., 0] / np.sqrt(uv[..., 0] ** 2 + self.crease**2)
        return np.stack((du, -uv[..., 1] / self.ridge_radius), axis=-1)
