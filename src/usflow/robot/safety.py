"""Safety layer between the controller and the arm: twist and force limits, watchdog, singularity.

:meth:`SafetyMonitor.check` either returns the twist to send (scaled into the limits) or raises
:class:`SafetyStop`, after which the loop stops the arm:

* **force limit**: ``|f| > max_force_n`` (e.g. 25 N) stops;
* **watchdog**: a wrench reading older than ``stale_after_s`` stops;
* **singularity** (thesis 3.2.4): a normalised Jacobian determinant below ``min_manipulability``
  refuses the command;
* **twist limits**: the probe twist is scaled uniformly so that ``|v| ≤ max_linear_m_s`` and
  ``|ω| ≤ max_angular_rad_s`` (the direction is kept).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.robot.interface import WrenchReading
from usflow.robot.kinematics import Kinematics

__all__ = ["SafetyLimits", "SafetyMonitor", "SafetyStop"]


class SafetyStop(RuntimeError):
    """A safety condition stopped the scan; ``reason`` is one of "force", "stale", "singularity"."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class SafetyLimits:
    """Thresholds of :class:`SafetyMonitor` (SI units)."""

    max_force_n: float = 25.0
    stale_after_s: float = 0.05
    min_manipulability: float = 0.01
    max_linear_m_s: float = 0.05
    max_angular_rad_s: float = 0.75

    def __post_init__(self) -> None:
        if min(self.max_force_n, self.stale_after_s, self.min_manipulability, self.max_linear_m_s,
               self.max_angular_rad_s) <= 0:
            raise ValueError("all safety limits must be positive")


class SafetyMonitor:
    """Applies :class:`SafetyLimits` with ``kinematics`` for the singularity check."""

    def __init__(self, *, limits: SafetyLimits | None = None, kinematics: Kinematics | None = None):
        self.limits = limits or SafetyLimits()
        self.kinematics = kinematics or Kinematics()

    def check(self, twist: np.ndarray, q: np.ndarray, reading: WrenchReading, now_s: float) -> np.ndarray:
        """Probe twist ``(6,)`` (v, ω) to send at joint state ``q`` ``(6,)`` given the latest
        ``reading`` at robot time ``now_s``; raises :class:`SafetyStop`."""
        lim = self.limits
        force = float(np.linalg.norm(reading.wrench[:3]))
        if force > lim.max_force_n:
            raise SafetyStop("force", f"contact force {force:.1f} N exceeds max_force_n={lim.max_force_n} N")
        age = now_s - reading.stamp_s
        if age > lim.stale_after_s:
            raise SafetyStop("stale", f"F/T reading is {age * 1e3:.0f} ms old (stale_after_s={lim.stale_after_s})")
        w = self.kinematics.manipulability(q)
        if w < lim.min_manipulability:
            raise SafetyStop("singularity", f"normalised |det J| = {w:.2e} below min_manipulability={lim.min_manipulability}")
        twist = np.asarray(twist, dtype=float)
        scale = min(1.0, lim.max_linear_m_s / max(np.linalg.norm(twist[:3]), 1e-12),
                    lim.max_angular_rad_s / max(np.linalg.norm(twist[3:]), 1e-12))
        return twist * scale
