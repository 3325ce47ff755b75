"""Hybrid force–position scanning controllers (thesis Section 3.2.3).

A controller maps an :class:`Observation` to the probe twist ``(v, ω)`` in probe coordinates:

* linear x, z ("the linear axes follow the reference positions"): a proportional position
  tracker with velocity feed-forward along :class:`PathReference`;
* linear y: the force law of Eq 3.5, or — with force control off — the same position tracker
  aimed ``press_depth_m`` below the reference;
* angular: ``"slerp"``, ``"ff"`` (Eqs 3.6–3.7) or ``"hybrid"`` (Eqs 3.8–3.9); ``ω_y = 0`` as in
  the thesis. The SLERP rate is the reference rate of Eqs 3.1–3.4 plus a tracking term
  ``k_o e(R, R_ref)`` that pulls the probe back to the SLERP orientation (the orientation
  counterpart of the position controller; ``orientation_gain_per_s=0`` leaves Eq 3.4 alone). In the
  hybrid law this is what makes Eq 3.9 a blend of two orientation estimates — the reference and
  the force-levelled normal — weighted by K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.robot.force_feedback import ForceFeedback
from usflow.robot.hybrid import FixedGain, NoiseAdaptiveGain, fuse
from usflow.robot.slerp import SlerpReference
from usflow.robot.trajectories import Trajectory

__all__ = ["Observation", "PathReference", "ScanController", "HoldController", "orientation_error"]


@dataclass(frozen=True)
class Observation:
    """What the controller sees each period: time ``t_s`` and period ``dt_s`` (s), the probe pose
    ``probe_pose`` ``(4, 4)`` in the base frame, and the F/T ``wrench`` ``(6,)`` (probe frame)."""

    t_s: float
    dt_s: float
    probe_pose: np.ndarray
    wrench: np.ndarray


class PathReference:
    """Position reference along a trajectory: P_0 for ``hold_s`` seconds, then P_0 → P_T at a
    constant ``speed_m_s`` along the polyline, then P_T."""

    def __init__(self, trajectory: Trajectory, *, speed_m_s: float, hold_s: float = 0.0):
        if speed_m_s < 0 or hold_s < 0:
            raise ValueError(f"speed_m_s and hold_s must be >= 0, got {speed_m_s}, {hold_s}")
        self.trajectory = trajectory
        self.speed = float(speed_m_s)
        self.hold_s = float(hold_s)
        self._s = trajectory.arc_length

    def arc(self, t_s: float) -> float:
        """Reference arc length (m) at time ``t_s``."""
        return float(np.clip(self.speed * (t_s - self.hold_s), 0.0, self._s[-1]))

    def state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference position ``(3,)`` m and velocity ``(3,)`` m/s at time ``t_s`` (the velocity is
        zero while holding and after the end)."""
        s = self.arc(t_s)
        i = min(int(np.searchsorted(self._s, s, side="right")) - 1, len(self._s) - 2)
        start = self.trajectory.positions[i]
        step = self.trajectory.positions[i + 1] - start
        length = self._s[i + 1] - self._s[i]
        moving = self.speed > 0 and 0 <= self.speed * (t_s - self.hold_s) < self._s[-1]
        velocity = self.speed * step / length if moving else np.zeros(3)
        return start + (s - self._s[i]) / length * step, velocity


def orientation_error(rotation: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Orientation error ``(3,)`` in the frame of ``rotation`` ``(3, 3)`` towards ``reference`` ``(3, 3)``:
    ``sin θ · axis`` of ``E = Rᵀ R_ref``, i.e. ``vee(E − Eᵀ) / 2`` (Siciliano et al., Robotics, §3.7.3),
    equal to the rotation vector to first order and cheap enough for every control period."""
    e = rotation.T @ reference
    return 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


class ScanController:
    """One of the thesis' scanning controllers (see module docstring).

    Args:
        name: label in tables and plots.
        orientation: ``"slerp"``, ``"ff"`` or ``"hybrid"``.
        force: the force law (Eqs 3.5–3.7); ``None`` turns force control off (needs ``"slerp"``).
        gain: fusion gain for ``"hybrid"`` (:class:`FixedGain` or :class:`NoiseAdaptiveGain`).
        position_gain_per_s: proportional gain of the position tracker, 1/s.
        press_depth_m: with force control off, how far below the reference surface to push, m.
        orientation_gain_per_s: ``k_o`` of the SLERP tracking term, 1/s.
    """

    def __init__(self, *, name: str, orientation: str, force: ForceFeedback | None = None,
                 gain: FixedGain | NoiseAdaptiveGain | None = None, position_gain_per_s: float = 5.0,
                 press_depth_m: float = 0.004, orientation_gain_per_s: float = 4.0):
        if orientation not in ("slerp", "ff", "hybrid"):
            raise ValueError(f"orientation must be 'slerp', 'ff' or 'hybrid', got {orientation!r}")
        if force is None and orientation != "slerp":
            raise ValueError(f"orientation={orientation!r} needs force feedback (force is None)")
        if (gain is None) == (orientation == "hybrid"):
            raise ValueError("gain must be given for orientation='hybrid' and only then")
        if position_gain_per_s <= 0 or press_depth_m < 0 or orientation_gain_per_s < 0:
            raise ValueError("position_gain_per_s must be > 0, press_depth_m and orientation_gain_per_s >= 0")
        self.name = str(name)
        self.orientation = orientation
        self.force = force
        self.gain = gain
        self.kp = float(position_gain_per_s)
        self.press_depth = float(press_depth_m)
        self.ko = float(orientation_gain_per_s)
        self.path: PathReference | None = None

    def reset(self, path: PathReference) -> None:
        """Start a scan along ``path``."""
        self.path = path
        self._slerp = SlerpReference(path.trajectory)
        if self.gain is not None:
            self.gain.reset()

    def __call__(self, obs: Observation) -> np.ndarray:
        """Probe twist ``(6,)`` = (v m/s, ω rad/s) in probe coordinates."""
        if self.path is None:
            raise RuntimeError("call reset(path) before the first observation")
        rot, p = obs.probe_pose[:3, :3], obs.probe_pose[:3, 3]
        target, velocity = self.path.state(obs.t_s)
        if self.force is None:
            target = target - self.press_depth * rot[:, 1]
        v = rot.T @ (velocity + self.kp * (target - p))
        force = obs.wrench[:3]
        if self.force is not None:
            v[1] = self.force.linear_velocity_y(force)
        if self.orientation == "ff":
            omega = self.force.angular_velocity(force)
        else:
            reference, omega = self._slerp.step(p, p + (rot @ v) * obs.dt_s, obs.dt_s)
            omega = omega + self.ko * orientation_error(rot, reference)
            if self.orientation == "hybrid":
                omega = fuse(omega, self.force.angular_velocity(force), self.gain.update(force, obs.dt_s))
        omega[1] = 0.0
        return np.concatenate((v, omega))


class HoldController:
    """Keeps the arm still: the thesis' upper bound, the arm locked at constant force.

    Args:
        name: label in tables and plots.
    """

    def __init__(self, *, name: str):
        self.name = str(name)

    def reset(self, path: PathReference) -> None:
        """Nothing to prepare."""

    def __call__(self, obs: Observation) -> np.ndarray:
        """Zero twist ``(6,)``."""
        return np.zeros(6)
