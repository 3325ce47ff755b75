"""SLERP orientation reference along a trajectory (thesis Eqs 3.1–3.4).

* Eq 3.1, progress. The thesis writes ``r_t = d(p_t, p_T) / d(p_0, p_T)``, which is 1 at the start
  and, put into Eq 3.2, would return ``q_T`` there. We use the progress it stands for, from the
  Euclidean distances to the start and to the goal of the current segment,
  ``r_t = d(p_t, p_0) / (d(p_t, p_0) + d(p_t, p_T))`` — 0 at P_0, 1 at P_T, equal to
  ``1 − d(p_t, p_T) / d(p_0, p_T)`` on the segment, and bounded off it. For trajectories with
  intermediate poses the segment is the one nearest to ``p_t``.
* Eq 3.2, interpolation: :class:`scipy.spatial.transform.Slerp`. It interpolates rotations, so
  ``q`` and ``−q`` give the same result and the shorter arc is always taken (the thesis'
  ``θ_t = 2 acos(q_0 · q_T)`` is the rotation angle; the quaternion formula needs half of it).
* Eqs 3.3–3.4, angular velocity in the probe (end-effector) frame from successive quaternions,
  ``δq = q_t⁻¹ q_t+1``, ``ω = log(δq) / Δt``: the rotation vector of ``δq`` (the thesis'
  ``quat2euler``, equal to it to first order) divided by the period. Within segment i, SLERP is
  ``q(r) = q_i exp(r w_i)`` with ``w_i = log(q_i⁻¹ q_i+1)`` (exactly how scipy's Slerp evaluates
  it), so ``δq = exp((r_t+1 − r_t) w_i)`` and :meth:`SlerpReference.step` uses that closed form —
  the same number at a fraction of the cost of two Slerp calls, which matters at 500 Hz.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from usflow.robot.trajectories import Trajectory

__all__ = ["SlerpReference"]


class SlerpReference:
    """Orientation reference ``q(p)`` of a :class:`Trajectory`, as a function of the probe position."""

    def __init__(self, trajectory: Trajectory):
        self.trajectory = trajectory
        rotations = trajectory.rotations
        self._slerp = Slerp(np.arange(len(trajectory), dtype=float), rotations)
        self._start = rotations[:-1].as_matrix()
        self._log = (rotations[:-1].inv() * rotations[1:]).as_rotvec()

    def _segment_fraction(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        positions = np.atleast_2d(np.asarray(positions, dtype=float))
        i, _ = self.trajectory.nearest_segment(positions)
        d0 = np.linalg.norm(positions - self.trajectory.positions[i], axis=1)
        d1 = np.linalg.norm(positions - self.trajectory.positions[i + 1], axis=1)
        return i, d0 / (d0 + d1)

    def progress(self, positions: np.ndarray) -> np.ndarray:
        """Eq 3.1 for ``positions`` ``(M, 3)`` m: ``i + r_t`` ``(M,)`` on each one's nearest segment ``i``,
        in ``[0, N − 1]``."""
        i, r = self._segment_fraction(positions)
        return i + r

    def orientation(self, positions: np.ndarray) -> Rotation:
        """Eq 3.2: reference orientations (M rotations) at ``positions`` ``(M, 3)``."""
        return self._slerp(self.progress(positions))

    def step(self, position: np.ndarray, next_position: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference orientation matrix ``(3, 3)`` at ``position`` (Eq 3.2) and the reference angular
        velocity ``(3,)`` rad/s in the probe frame (Eqs 3.3–3.4) while the probe moves to
        ``next_position`` in ``dt`` s. Positions ``(3,)`` m."""
        if dt <= 0:
            raise ValueError(f"dt must be positive seconds, got {dt}")
        (i0, i1), (r0, r1) = self._segment_fraction(np.stack((position, next_position)))
        if i0 == i1:
            omega = (r1 - r0) * self._log[i0] / dt
        else:
            q = self._slerp([i0 + r0, i1 + r1])
            omega = (q[0].inv() * q[1]).as_rotvec() / dt
        return self._start[i0] @ Rotation.from_rotvec(r0 * self._log[i0]).as_matrix(), omega
