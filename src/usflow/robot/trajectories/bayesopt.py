"""Bayesian-optimised palpation (thesis 3.2.2, method 2): find the densest vessel region, scan along it.

Each palpation at body coordinates ``uv`` reveals how strongly a vessel lies below (pulsation felt
by the F/T sensor): the surface's :class:`~usflow.robot.anatomy.VesselMap` gives that strength in
[0, 1] plus measurement noise. A
Gaussian process (scikit-learn, Matérn-5/2 × constant + white noise, hyper-parameters fitted by
maximum marginal likelihood at every step) models the map; the next palpation maximises expected
improvement over a candidate grid. Once expected improvement is negligible (or the budget is
spent) the path follows the densest vessel region: it runs through the maximum of the posterior
mean along the principal axis of the region where the mean exceeds half its maximum (oriented
like the landmark line), and at stations along that axis takes the lateral offset of the maximum
posterior mean, smoothed by a quadratic fit. The poses on that path are the contact poses measured by touching
the surface there (surface point and normal, the normal with ``normal_noise_deg`` of error).

:func:`grid_search_palpations` counts the palpations a raster grid search needs to reach the same
region, for comparison.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import norm
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

from usflow.robot.anatomy import VesselMap
from usflow.robot.surfaces import Surface
from usflow.robot.trajectories.base import Trajectory, TrajectoryPlan

__all__ = ["BayesOptTrajectory", "expected_improvement", "grid_search_palpations", "candidate_grid"]


def candidate_grid(surface: Surface, spacing_m: float, margin_m: float) -> np.ndarray:
    """Raster grid ``(M, 2)`` over the body's top face, ``margin_m`` inside its edge (u fastest)."""
    half = surface.half_extent - margin_m
    if np.any(half <= 0) or spacing_m <= 0:
        raise ValueError("spacing_m must be > 0 and margin_m smaller than the surface half extent")
    u = np.arange(-half[0], half[0] + 1e-12, spacing_m)
    v = np.arange(-half[1], half[1] + 1e-12, spacing_m)
    vv, uu = np.meshgrid(v, u, indexing="ij")
    return np.column_stack((uu.ravel(), vv.ravel()))


def expected_improvement(mean: np.ndarray, std: np.ndarray, best: float, xi: float = 0.01) -> np.ndarray:
    """Expected improvement ``(M,)`` over ``best`` of a Gaussian posterior ``mean``, ``std`` ``(M,)``."""
    std = np.maximum(std, 1e-12)
    z = (mean - best - xi) / std
    return (mean - best - xi) * norm.cdf(z) + std * norm.pdf(z)


def grid_search_palpations(vessels: VesselMap, grid: np.ndarray, fraction: float = 0.9) -> int:
    """Palpations a raster search over ``grid`` ``(M, 2)`` makes before touching a point whose true
    strength is at least ``fraction`` of the grid's maximum (the densest region)."""
    s = vessels.strength(grid)
    return int(np.argmax(s >= fraction * s.max())) + 1


class BayesOptTrajectory:
    """Trajectory source: GP + expected-improvement palpation, then the ridge of the posterior mean.

    Args:
        name: label in tables and plots.
        n_initial: random palpations before the GP is used.
        max_palpations: palpation budget.
        min_palpations: never stop before this many (a GP fitted to a few misses sees only noise).
        ei_tolerance: stop when the best expected improvement is below this.
        grid_spacing_m: spacing of the candidate (and grid-search) grid, m.
        margin_m: keep palpations this far inside the body's edge, m.
        path_margin_m: keep the scan path this far inside the body's edge (half the probe face and
            more, so the whole face stays on the body), m.
        path_length_m: length of the scan path along the ridge, m.
        n_waypoints: poses on the path.
        normal_noise_deg: std of the tilt error of each measured contact normal, degrees.
        found_fraction: a palpation "finds" the densest region at this fraction of the maximum.
    """

    def __init__(self, *, name: str, n_initial: int = 5, max_palpations: int = 40, min_palpations: int = 15,
                 ei_tolerance: float = 1e-3, grid_spacing_m: float = 0.004, margin_m: float = 0.01,
                 path_margin_m: float = 0.025,
                 path_length_m: float = 0.08, n_waypoints: int = 6, normal_noise_deg: float = 2.0,
                 found_fraction: float = 0.9):
        self.name = str(name)
        if not 1 <= n_initial <= min_palpations <= max_palpations or n_waypoints < 2 or path_length_m <= 0:
            raise ValueError("need 1 <= n_initial <= min_palpations <= max_palpations, n_waypoints >= 2 and path_length_m > 0")
        self.n_initial, self.min_palpations, self.max_palpations = int(n_initial), int(min_palpations), int(max_palpations)
        self.ei_tolerance, self.grid_spacing, self.margin = float(ei_tolerance), float(grid_spacing_m), float(margin_m)
        self.path_margin = float(path_margin_m)
        self.path_length, self.n_waypoints = float(path_length_m), int(n_waypoints)
        self.normal_noise_deg, self.found_fraction = float(normal_noise_deg), float(found_fraction)

    @staticmethod
    def _vessels(surface: Surface) -> VesselMap:
        if surface.vessels is None:
            raise ValueError(f"surface {surface.name!r} has no vessels to palpate (set its vessels map)")
        return surface.vessels

    @staticmethod
    def _gp(vessels: VesselMap, seed: int) -> GaussianProcessRegressor:
        kernel = ConstantKernel(0.3, (1e-3, 10.0)) * Matern(0.015, (0.003, 0.2), nu=2.5) + WhiteKernel(
            vessels.noise**2 + 1e-6, (1e-6, 0.1))
        return GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=1, random_state=seed)

    def palpate(self, surface: Surface, seed: int) -> tuple[np.ndarray, np.ndarray, GaussianProcessRegressor]:
        """Run the optimisation: palpated ``uv`` ``(P, 2)``, readings ``(P,)`` and the fitted GP."""
        vessels = self._vessels(surface)
        rng = np.random.default_rng(seed)
        grid = candidate_grid(surface, self.grid_spacing, self.margin)
        chosen = list(rng.choice(len(grid), self.n_initial, replace=False))
        readings = list(vessels.palpate(grid[chosen], rng))
        gp = self._gp(vessels, seed)
        while True:
            with warnings.catch_warnings():  # with few palpations the fitted noise level often sits on a bound
                warnings.simplefilter("ignore", ConvergenceWarning)
                gp.fit(grid[chosen], readings)
            if len(chosen) >= self.max_palpations:
                break
            mean, std = gp.predict(grid, return_std=True)
            ei = expected_improvement(mean, std, float(np.max(gp.predict(grid[chosen]))))
            ei[chosen] = -np.inf
            if ei.max() < self.ei_tolerance and len(chosen) >= self.min_palpations:
                break
            chosen.append(int(np.argmax(ei)))
            readings.append(float(vessels.palpate(grid[chosen[-1:]], rng)[0]))
        return grid[chosen], np.asarray(readings), gp

    def ridge(self, surface: Surface, gp: GaussianProcessRegressor) -> np.ndarray:
        """Path ``(n_waypoints, 2)`` in body coordinates along the densest vessel region (module
        docstring), moved inwards if needed so the whole path stays ``path_margin_m`` inside the body."""
        bound = surface.half_extent - self.path_margin
        grid = candidate_grid(surface, self.grid_spacing / 2, self.margin)
        mean = gp.predict(grid)
        dense = mean >= 0.5 * mean.max()
        weights = mean[dense] / mean[dense].sum()
        centred = grid[dense] - weights @ grid[dense]
        direction = np.linalg.eigh((centred * weights[:, None]).T @ centred)[1][:, -1]
        direction *= np.sign(direction @ (surface.landmarks["goal"] - surface.landmarks["start"])) or 1.0
        room = bound - self.path_length / 2 * np.abs(direction)
        if np.any(room < 0):
            raise ValueError(f"path_length_m={self.path_length} does not fit on surface {surface.name!r}")
        centre = np.clip(grid[np.argmax(mean)], -room, room)
        lateral = np.array([-direction[1], direction[0]])
        stations = np.linspace(-self.path_length / 2, self.path_length / 2, 4 * self.n_waypoints)
        offsets = np.linspace(-0.02, 0.02, 41)
        pts = centre + stations[:, None, None] * direction + offsets[None, :, None] * lateral
        inside = np.all(np.abs(pts) <= bound, axis=-1)
        mean = np.where(inside, gp.predict(pts.reshape(-1, 2)).reshape(inside.shape), -np.inf)
        s = np.linspace(stations[0], stations[-1], self.n_waypoints)
        fit = np.polyval(np.polyfit(stations, offsets[np.argmax(mean, axis=1)], 2), s)
        uv = centre + s[:, None] * direction + fit[:, None] * lateral
        return np.clip(uv, -bound, bound)

    def __call__(self, surface: Surface, seed: int) -> TrajectoryPlan:
        """Palpate, then build the trajectory along the densest vessel region of ``surface``."""
        uv_palpated, _, gp = self.palpate(surface, seed)
        uv = self.ridge(surface, gp)
        exact = Trajectory.from_surface_points(surface.point(uv), surface.normal(uv))
        trajectory = exact.perturbed(np.random.default_rng(seed + 1), tilt_std_deg=self.normal_noise_deg)
        vessels = self._vessels(surface)
        truth = vessels.strength(uv_palpated)
        grid = candidate_grid(surface, self.grid_spacing, self.margin)
        target = self.found_fraction * vessels.strength(grid).max()
        found = np.flatnonzero(truth >= target)
        metrics = {
            "palpations": len(uv_palpated),
            "palpations_to_find": int(found[0]) + 1 if found.size else -1,
            "grid_search_palpations_to_find": grid_search_palpations(vessels, grid, self.found_fraction),
            "grid_size": len(grid),
            "path_vessel_strength": float(vessels.strength(uv).mean()),
        }
        return TrajectoryPlan(trajectory, surface.point(uv_palpated), metrics)
