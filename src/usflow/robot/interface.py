"""The robot interface the scanning loop talks to (kinematic mock or a real UR e-Series arm)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from usflow.robot.frames import ProbeMount

__all__ = ["RobotInterface", "WrenchReading"]


@dataclass(frozen=True)
class WrenchReading:
    """One F/T sample: ``wrench`` ``(6,)`` = (f N, τ N·m) that the probe exerts on the body, in probe
    coordinates at the probe-face centre, and ``stamp_s``, the time it was measured (robot clock, s)."""

    wrench: np.ndarray
    stamp_s: float


class RobotInterface(ABC):
    """A velocity-controlled arm carrying an ultrasound probe through ``mount``.

    Every command is held for one control period ``period_s``; :meth:`send_twist` returns when the
    next period starts, so a loop calling it runs at the control rate.
    """

    mount: ProbeMount
    period_s: float

    @abstractmethod
    def time_s(self) -> float:
        """Robot clock, seconds."""

    @abstractmethod
    def joint_positions(self) -> np.ndarray:
        """Measured joint angles ``(6,)``, radians."""

    @abstractmethod
    def tcp_pose(self) -> np.ndarray:
        """Measured flange pose in the base frame, ``(4, 4)``, metres."""

    @abstractmethod
    def wrench(self) -> WrenchReading:
        """Latest F/T reading (see :class:`WrenchReading`)."""

    @abstractmethod
    def zero_wrench(self) -> None:
        """Zero the F/T sensor at the current reading (call out of contact)."""

    @abstractmethod
    def send_twist(self, twist: np.ndarray) -> None:
        """Command the flange twist ``(6,)`` = (v m/s, ω rad/s) in flange coordinates for one period."""

    @abstractmethod
    def stop(self) -> None:
        """Stop the arm; later :meth:`send_twist` calls raise RuntimeError."""

    def probe_pose(self) -> np.ndarray:
        """Measured probe pose in the base frame, ``(4, 4)``."""
        return self.mount.probe_pose(self.tcp_pose())
