"""Point-cloud reference trajectory (thesis 3.2.2, method 3): RGB-D scan, DBSCAN, PCA normals, landmarks.

1. :func:`simulate_rgbd_scan`: an RGB-D camera above the body samples its surface on a regular
   grid; each point gets depth noise along the camera ray, and a fraction of "flying pixels"
   (outliers) is scattered through the volume between camera and body.
2. :func:`remove_outliers`: DBSCAN (scikit-learn); points labelled noise are dropped.
3. :func:`estimate_normals`: PCA over the ``k`` nearest neighbours (scipy cKDTree) — the normal is
   the eigenvector of the smallest eigenvalue of the neighbourhood covariance, flipped to face the
   camera (outward); the neighbourhood centroid is the denoised surface point.
4. :class:`PointCloudTrajectory`: the user marks the start and goal landmarks (the surface's
   ``start``/``goal``); waypoints between them take the denoised point and normal of the nearest
   cloud point, with the probe axis along the inward normal.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import DBSCAN

from usflow.robot.surfaces import Surface
from usflow.robot.trajectories.base import Trajectory, TrajectoryPlan

__all__ = ["simulate_rgbd_scan", "remove_outliers", "estimate_normals", "PointCloudTrajectory"]


def simulate_rgbd_scan(surface: Surface, camera_position_m: np.ndarray, rng: np.random.Generator, *,
                       spacing_m: float = 0.002, depth_noise_m: float = 0.0007,
                       outlier_fraction: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Simulated RGB-D point cloud ``(M, 3)`` of ``surface`` in the base frame (metres), and a
    boolean ``(M,)`` marking the outliers."""
    camera = np.asarray(camera_position_m, dtype=float)
    if camera.shape != (3,) or spacing_m <= 0 or depth_noise_m < 0 or not 0 <= outlier_fraction < 1:
        raise ValueError("camera_position_m needs 3 values, spacing_m > 0, depth_noise_m >= 0, outlier_fraction in [0, 1)")
    h = surface.half_extent
    u, v = (np.arange(-hk + spacing_m / 2, hk, spacing_m) for hk in h)
    uv = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    points = surface.point(uv)
    rays = points - camera
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    points = points + depth_noise_m * rng.standard_normal((len(points), 1)) * rays
    n_out = int(round(outlier_fraction * len(points)))
    low = np.append(surface.origin[:2] - h, points[:, 2].min())
    high = np.append(surface.origin[:2] + h, camera[2] - 0.05)
    outliers = rng.uniform(low, high, (n_out, 3))
    order = rng.permutation(len(points) + n_out)
    return np.vstack((points, outliers))[order], (order >= len(points))


def remove_outliers(cloud: np.ndarray, *, eps_m: float = 0.006, min_samples: int = 10) -> np.ndarray:
    """Boolean mask ``(M,)`` of the points of ``cloud`` ``(M, 3)`` that DBSCAN keeps (not noise)."""
    cloud = np.asarray(cloud, dtype=float)
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise ValueError(f"cloud must have shape (M, 3), got {cloud.shape}")
    return DBSCAN(eps=eps_m, min_samples=min_samples).fit(cloud).labels_ >= 0


def estimate_normals(cloud: np.ndarray, camera_position_m: np.ndarray, *, k: int = 40,
                     query: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """PCA normals of ``cloud`` ``(M, 3)`` at ``query`` points ``(Q, 3)`` (default: every cloud point).

    Returns the neighbourhood centroids ``(Q, 3)`` and unit normals ``(Q, 3)`` oriented towards
    ``camera_position_m`` ``(3,)``.
    """
    cloud = np.asarray(cloud, dtype=float)
    if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) < k or k < 3:
        raise ValueError(f"cloud must have shape (M, 3) with M >= k >= 3, got {cloud.shape} and k={k}")
    query = cloud if query is None else np.atleast_2d(np.asarray(query, dtype=float))
    _, idx = cKDTree(cloud).query(query, k=k)
    nbrs = cloud[idx]
    centroids = nbrs.mean(axis=1)
    centred = nbrs - centroids[:, None]
    _, vectors = np.linalg.eigh(np.einsum("qki,qkj->qij", centred, centred))
    normals = vectors[:, :, 0]
    flip = np.einsum("qi,qi->q", normals, np.asarray(camera_position_m) - centroids) < 0
    normals[flip] *= -1
    return centroids, normals


class PointCloudTrajectory:
    """Trajectory source from a simulated RGB-D scan (see module docstring).

    Args:
        name: label in tables and plots.
        camera_offset_m: camera position relative to the surface origin, ``(3,)`` m.
        spacing_m, depth_noise_m, outlier_fraction: scan parameters (:func:`simulate_rgbd_scan`).
        eps_m, min_samples: DBSCAN parameters.
        k: neighbours for the PCA normals.
        n_waypoints: poses from the start to the goal landmark.
    """

    def __init__(self, *, name: str, camera_offset_m=(0.0, 0.0, 0.4), spacing_m: float = 0.002, depth_noise_m: float = 0.0007,
                 outlier_fraction: float = 0.03, eps_m: float = 0.006, min_samples: int = 10, k: int = 40,
                 n_waypoints: int = 8):
        self.name = str(name)
        self.camera_offset = np.asarray(camera_offset_m, dtype=float)
        self.scan = {"spacing_m": spacing_m, "depth_noise_m": depth_noise_m, "outlier_fraction": outlier_fraction}
        self.eps, self.min_samples, self.k, self.n_waypoints = float(eps_m), int(min_samples), int(k), int(n_waypoints)

    def __call__(self, surface: Surface, seed: int) -> TrajectoryPlan:
        """Scan ``surface``, clean the cloud and build the landmark-to-landmark trajectory."""
        rng = np.random.default_rng(seed)
        camera = surface.origin + self.camera_offset
        cloud, outlier = simulate_rgbd_scan(surface, camera, rng, **self.scan)
        keep = remove_outliers(cloud, eps_m=self.eps, min_samples=self.min_samples)
        clean = cloud[keep]
        tree = cKDTree(clean[:, :2])
        _, nearest = tree.query(surface.landmark_line(self.n_waypoints) + surface.origin[:2])
        points, normals = estimate_normals(clean, camera, k=self.k, query=clean[nearest])
        metrics = {"cloud_points": len(cloud), "outliers": int(outlier.sum()),
                   "outliers_kept": int(np.sum(keep & outlier)), "inliers_dropped": int(np.sum(~keep & ~outlier))}
        return TrajectoryPlan(Trajectory.from_surface_points(points, normals), clean, metrics)
