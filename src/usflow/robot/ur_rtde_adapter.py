""":class:`RobotInterface` for a real UR e-Series arm through ur_rtde (optional extra ``usflow[robot]``).

ur_rtde is imported only when :class:`URRTDERobot` connects. The translations between UR's
conventions and the package's are plain functions, unit-tested without a robot:

* UR poses are ``[x, y, z, rx, ry, rz]`` (metres, rotation vector in radians) in the base frame;
  the adapter sets the controller's TCP to the flange (``setTcp([0] * 6)``) so that
  ``getActualTCPPose`` is the flange pose and the probe mount stays in :class:`ProbeMount`;
* ``speedL`` takes the TCP twist ``[vx, vy, vz, wx, wy, wz]`` in **base** coordinates, while
  :meth:`RobotInterface.send_twist` receives it in flange coordinates;
* ``getActualTCPForce`` is the wrench at the TCP in base coordinates, taken here as the wrench
  the environment applies to the tool (``wrench_sign = −1`` turns it into the wrench the probe
  exerts, the package's convention); it is moved to the probe-face centre and rotated into the
  probe frame. Check the sign once on the arm: pressing the probe down must read f_y < 0.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from usflow.robot.frames import ProbeMount, check_transform, cross, transform
from usflow.robot.interface import RobotInterface, WrenchReading

__all__ = ["URRTDERobot", "ur_pose_to_matrix", "matrix_to_ur_pose", "flange_twist_to_base", "tcp_wrench_to_probe"]


def ur_pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """UR pose ``(6,)`` ``[x, y, z, rx, ry, rz]`` (m, rotation vector rad) → ``(4, 4)`` transform."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (6,):
        raise ValueError(f"pose must be [x, y, z, rx, ry, rz], got shape {pose.shape}")
    return transform(Rotation.from_rotvec(pose[3:]), pose[:3])


def matrix_to_ur_pose(pose: np.ndarray) -> np.ndarray:
    """``(4, 4)`` transform → UR pose ``(6,)`` ``[x, y, z, rx, ry, rz]``."""
    pose = check_transform(pose, "pose")
    return np.concatenate((pose[:3, 3], Rotation.from_matrix(pose[:3, :3]).as_rotvec()))


def flange_twist_to_base(twist: np.ndarray, tool_pose: np.ndarray) -> np.ndarray:
    """Flange twist ``(6,)`` (v, ω) in flange coordinates → ``speedL`` vector ``(6,)`` in base coordinates."""
    twist = np.asarray(twist, dtype=float)
    if twist.shape != (6,):
        raise ValueError(f"twist must have shape (6,), got {twist.shape}")
    rot = check_transform(tool_pose, "tool_pose")[:3, :3]
    return np.concatenate((rot @ twist[:3], rot @ twist[3:]))


def tcp_wrench_to_probe(wrench: np.ndarray, tool_pose: np.ndarray, mount: ProbeMount,
                        wrench_sign: float = -1.0) -> np.ndarray:
    """UR TCP wrench ``(6,)`` (base coordinates, at the flange) → the package's wrench ``(6,)``: what
    the probe exerts, in probe coordinates at the probe-face centre (see module docstring)."""
    wrench = wrench_sign * np.asarray(wrench, dtype=float)
    if wrench.shape != (6,):
        raise ValueError(f"wrench must have shape (6,), got {wrench.shape}")
    probe = mount.probe_pose(tool_pose)
    torque_at_probe = wrench[3:] + cross(check_transform(tool_pose, "tool_pose")[:3, 3] - probe[:3, 3], wrench[:3])
    return np.concatenate((probe[:3, :3].T @ wrench[:3], probe[:3, :3].T @ torque_at_probe))


class URRTDERobot(RobotInterface):
    """A UR e-Series arm driven with ``speedL`` at ``rate_hz``.

    Args:
        host: robot IP address.
        mount: probe mount on the flange.
        rate_hz: control rate (RTDE: up to 500 Hz on e-Series).
        acceleration_m_s2: ``speedL`` acceleration.
        wrench_sign: sign that turns ``getActualTCPForce`` into the wrench the probe exerts.
        control, receive: already connected ``RTDEControlInterface`` / ``RTDEReceiveInterface``
            (connected to ``host`` when omitted).
    """

    def __init__(self, *, host: str, mount: ProbeMount | None = None, rate_hz: float = 500.0,
                 acceleration_m_s2: float = 0.5, wrench_sign: float = -1.0, control=None, receive=None):
        if not 0 < rate_hz <= 500 or acceleration_m_s2 <= 0 or wrench_sign not in (-1.0, 1.0):
            raise ValueError("rate_hz must be in (0, 500], acceleration_m_s2 > 0 and wrench_sign ±1")
        if control is None or receive is None:
            try:
                import rtde_control
                import rtde_receive
            except ImportError as err:
                raise ImportError("ur_rtde is not installed: pip install 'usflow[robot]'") from err
            control = control or rtde_control.RTDEControlInterface(host)
            receive = receive or rtde_receive.RTDEReceiveInterface(host)
        self.control, self.receive = control, receive
        self.mount = mount or ProbeMount()
        self.period_s = 1.0 / rate_hz
        self.acceleration = float(acceleration_m_s2)
        self.wrench_sign = float(wrench_sign)
        self.control.setTcp([0.0] * 6)
        self._t0 = time.monotonic()
        self._robot_stamp, self._stamp = None, 0.0
        self._stopped = False

    def time_s(self) -> float:
        return time.monotonic() - self._t0

    def joint_positions(self) -> np.ndarray:
        return np.asarray(self.receive.getActualQ(), dtype=float)

    def tcp_pose(self) -> np.ndarray:
        return ur_pose_to_matrix(self.receive.getActualTCPPose())

    def wrench(self) -> WrenchReading:
        robot_stamp = self.receive.getTimestamp()
        if robot_stamp != self._robot_stamp:  # a new RTDE packet: the reading is fresh now
            self._robot_stamp, self._stamp = robot_stamp, self.time_s()
        wrench = tcp_wrench_to_probe(self.receive.getActualTCPForce(), self.tcp_pose(), self.mount, self.wrench_sign)
        return WrenchReading(wrench, self._stamp)

    def zero_wrench(self) -> None:
        self.control.zeroFtSensor()

    def send_twist(self, twist: np.ndarray) -> None:
        if self._stopped:
            raise RuntimeError("the robot is stopped; no further twist is accepted")
        start = self.control.initPeriod()
        self.control.speedL(flange_twist_to_base(twist, self.tcp_pose()).tolist(), self.acceleration, self.period_s)
        self.control.waitPeriod(start)

    def stop(self) -> None:
        self.control.speedStop()
        self._stopped = True
