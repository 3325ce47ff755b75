"""The reference-trajectory type shared by all sources: probe poses P_0 … P_T (thesis 3.2.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from usflow.robot.frames import probe_orientation

__all__ = ["Trajectory", "TrajectoryPlan"]


@dataclass(frozen=True)
class Trajectory:
    """Probe poses ``P_i = {p_i, q_i}`` in the robot base frame.

    Args:
        positions: ``(N, 3)`` probe-face centres, metres, N ≥ 2.
        quaternions: ``(N, 4)`` probe orientations, scalar-last (scipy) order; normalised on creation.
    """

    positions: np.ndarray
    quaternions: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.positions, dtype=float)
        q = np.asarray(self.quaternions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise ValueError(f"positions must have shape (N, 3) with N >= 2, got {p.shape}")
        if q.shape != (p.shape[0], 4):
            raise ValueError(f"quaternions must have shape ({p.shape[0]}, 4) (x, y, z, w), got {q.shape}")
        norms = np.linalg.norm(q, axis=1, keepdims=True)
        if not (np.all(np.isfinite(p)) and np.all(norms > 1e-9)):
            raise ValueError("positions must be finite and quaternions non-zero")
        if np.any(np.linalg.norm(np.diff(p, axis=0), axis=1) < 1e-9):
            raise ValueError("positions must not repeat consecutively")
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "quaternions", q / norms)

    @classmethod
    def from_surface_points(cls, points: np.ndarray, outward_normals: np.ndarray) -> "Trajectory":
        """Poses at ``points`` ``(N, 3)`` with the probe axis along the inward normal (y = outward
        normal ``(N, 3)``) and the array (x) along the path's forward direction."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[0] < 2:
            raise ValueError(f"points must have shape (N, 3) with N >= 2, got {points.shape}")
        step = np.diff(points, axis=0)
        forward = np.vstack((step, step[-1:]))
        return cls(points, probe_orientation(outward_normals, forward).as_quat())

    def perturbed(self, rng: np.random.Generator, *, position_std_m: float = 0.0, tilt_std_deg: float = 0.0) -> "Trajectory":
        """A copy with Gaussian position noise (m, per axis) and tilt noise about each pose's probe x
        and z axes (degrees, per axis) — the errors of a measured pose."""
        n = len(self)
        tilt = np.deg2rad(tilt_std_deg) * rng.standard_normal((n, 3)) * np.array([1.0, 0.0, 1.0])
        positions = self.positions + position_std_m * rng.standard_normal((n, 3))
        return Trajectory(positions, (self.rotations * Rotation.from_rotvec(tilt)).as_quat())

    def __len__(self) -> int:
        return self.positions.shape[0]

    @property
    def rotations(self) -> Rotation:
        """The N orientations as one scipy :class:`Rotation`."""
        return Rotation.from_quat(self.quaternions)

    @property
    def arc_length(self) -> np.ndarray:
        """Cumulative path length ``(N,)`` at each pose, metres (0 at P_0)."""
        return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(self.positions, axis=0), axis=1))))

    def nearest_segment(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For points ``(M, 3)`` (or ``(3,)``): the nearest segment index ``i`` ``(M,)`` (between P_i and
        P_i+1) and the clipped fraction ``t ∈ [0, 1]`` ``(M,)`` of each point's projection along it."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.shape[-1] != 3 or pts.ndim != 2:
            raise ValueError(f"points must have shape (M, 3) or (3,), got {np.shape(points)}")
        a = self.positions[:-1]
        ab = self.positions[1:] - a
        rel = pts[:, None, :] - a[None]
        t = np.clip((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        dist2 = ((rel - t[..., None] * ab) ** 2).sum(-1)
        i = np.argmin(dist2, axis=1)
        return i, t[np.arange(len(pts)), i]

    def path_coordinate(self, points: np.ndarray) -> np.ndarray:
        """Arc length ``(M,)`` m of the projections of ``points`` ``(M, 3)`` on the polyline."""
        i, t = self.nearest_segment(points)
        s = self.arc_length
        return s[i] + t * (s[i + 1] - s[i])


@dataclass(frozen=True)
class TrajectoryPlan:
    """What a trajectory source produced: the ``trajectory``, the body points it sampled
    ``samples`` ``(M, 3)`` in the base frame (waypoints, palpations or the cleaned point cloud —
    for plots) and scalar ``metrics`` describing the planning."""

    trajectory: Trajectory
    samples: np.ndarray
    metrics: dict
