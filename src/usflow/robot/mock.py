"""Kinematic mock of a UR3e scanning a soft body: joint integration, contact, F/T sensor."""

from __future__ import annotations

import numpy as np

from usflow.robot.contact import ContactModel, ContactState
from usflow.robot.frames import ProbeMount, cross
from usflow.robot.ft_sensor import FTSensor
from usflow.robot.interface import RobotInterface, WrenchReading
from usflow.robot.kinematics import Kinematics, check_joints
from usflow.robot.surfaces import Surface

__all__ = ["KinematicMock"]


class KinematicMock(RobotInterface):
    """A perfectly tracking velocity-controlled UR3e touching a soft surface.

    Each :meth:`send_twist` converts the flange twist to joint velocities by resolved rate
    (:meth:`Kinematics.resolved_rate`, joint-speed limits applied), integrates them for one
    period (explicit Euler) and updates the contact (:class:`ContactModel`) and the F/T reading
    (:class:`FTSensor`), stamped with the mock clock.

    Args:
        surface: the body being scanned.
        q0: initial joint angles ``(6,)`` rad.
        rate_hz: control rate, 125–500 Hz (UR e-Series RTDE runs at up to 500 Hz).
        mount: probe mount on the flange.
        contact: contact model.
        sensor: F/T sensor model.
        kinematics: arm kinematics (default UR3e).
        sensor_freeze_after_s: fault injection: after this mock time the sensor stops publishing
            (its stamp no longer advances); ``None`` never.

    Attribute ``contact`` is the ground-truth :class:`ContactState` after the latest period
    (not part of :class:`RobotInterface`).
    """

    def __init__(self, *, surface: Surface, q0: np.ndarray, rate_hz: float = 500.0, mount: ProbeMount | None = None,
                 contact: ContactModel | None = None, sensor: FTSensor | None = None,
                 kinematics: Kinematics | None = None, sensor_freeze_after_s: float | None = None):
        if not 125.0 <= rate_hz <= 500.0:
            raise ValueError(f"rate_hz must be in [125, 500] Hz, got {rate_hz}")
        self.surface = surface
        self.period_s = 1.0 / rate_hz
        self.mount = mount or ProbeMount()
        self.contact_model = contact or ContactModel()
        self.sensor = sensor or FTSensor()
        self.kinematics = kinematics or Kinematics()
        self.sensor_freeze_after_s = sensor_freeze_after_s
        self._q = check_joints(q0, "q0").copy()
        self._t = 0.0
        self._stopped = False
        self._update(np.zeros(3), np.zeros(3))

    def _update(self, face_velocity: np.ndarray, angular_velocity: np.ndarray) -> None:
        self._frames = self.kinematics.frames(self._q)
        self.contact: ContactState = self.contact_model.wrench(
            self.surface, self.mount.probe_pose(self._frames[6]), face_velocity, angular_velocity)
        measured = self.sensor.measure(self.contact.wrench, self.contact.normal_force_n, self.period_s)
        if self.sensor_freeze_after_s is None or self._t <= self.sensor_freeze_after_s:
            self._reading = WrenchReading(measured, self._t)

    def move_to(self, q: np.ndarray) -> None:
        """Put the arm at joint angles ``q`` ``(6,)`` at once (a position move whose duration is not
        simulated), e.g. into contact after zeroing the sensor out of contact."""
        self._q = check_joints(q).copy()
        self._update(np.zeros(3), np.zeros(3))

    def time_s(self) -> float:
        return self._t

    def joint_positions(self) -> np.ndarray:
        return self._q.copy()

    def tcp_pose(self) -> np.ndarray:
        return self._frames[6].copy()

    def wrench(self) -> WrenchReading:
        return self._reading

    def zero_wrench(self) -> None:
        self.sensor.zero()
        self._reading = WrenchReading(self.sensor.last_raw - self.sensor.offset, self._reading.stamp_s)

    def send_twist(self, twist: np.ndarray) -> None:
        if self._stopped:
            raise RuntimeError("the robot is stopped; no further twist is accepted")
        jac = self.kinematics.jacobian_from_frames(self._frames, "tool")
        qdot = self.kinematics.resolved_rate(jac, twist)
        realised = jac @ qdot
        rot = self._frames[6, :3, :3]
        face_velocity = rot @ (realised[:3] + cross(realised[3:], self.mount.tool_T_probe[:3, 3]))
        self._q = self._q + qdot * self.period_s
        self._t += self.period_s
        self._update(face_velocity, rot @ realised[3:])

    def stop(self) -> None:
        self._stopped = True
