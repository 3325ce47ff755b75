"""The scanning loop: read the arm, control, check safety, command — and log every period."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from usflow.robot.controller import HoldController, Observation, PathReference, ScanController
from usflow.robot.interface import RobotInterface
from usflow.robot.safety import SafetyMonitor, SafetyStop

__all__ = ["ScanLog", "run_scan"]


@dataclass
class ScanLog:
    """Per-period traces of a scan (n periods).

    ``t_s`` ``(n,)``; ``q`` ``(n, 6)`` rad; ``position`` ``(n, 3)`` m and ``quaternion`` ``(n, 4)``
    (scalar-last) of the probe in the base frame; ``wrench`` ``(n, 6)`` F/T readings (probe frame);
    ``twist`` ``(n, 6)`` probe twists sent; ``reference`` ``(n, 3)`` reference positions;
    ``stop_reason`` the :class:`SafetyStop` reason if the scan was stopped, else ``None``.
    """

    t_s: np.ndarray
    q: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    wrench: np.ndarray
    twist: np.ndarray
    reference: np.ndarray
    stop_reason: str | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """All traces by name (for ``np.savez``)."""
        return {k: getattr(self, k) for k in ("t_s", "q", "position", "quaternion", "wrench", "twist", "reference")}


def run_scan(robot: RobotInterface, controller: ScanController | HoldController, path: PathReference, *,
             duration_s: float, safety: SafetyMonitor | None = None, zero_sensor: bool = True) -> ScanLog:
    """Run ``controller`` on ``robot`` along ``path`` for ``duration_s`` seconds of robot time.

    The F/T sensor is zeroed first when ``zero_sensor`` (start out of contact). A
    :class:`SafetyStop` stops the arm and ends the scan early; the log then ends at the last period
    that was commanded and records the reason.
    """
    if duration_s <= 0:
        raise ValueError(f"duration_s must be positive seconds, got {duration_s}")
    safety = safety or SafetyMonitor()
    if zero_sensor:
        robot.zero_wrench()
    controller.reset(path)
    n = int(round(duration_s / robot.period_s))
    t, q, pos, rot = np.zeros(n), np.zeros((n, 6)), np.zeros((n, 3)), np.zeros((n, 3, 3))
    wrench, twist, ref = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 3))
    stop_reason, k = None, 0
    for k in range(n):
        now, joints, pose, reading = robot.time_s(), robot.joint_positions(), robot.probe_pose(), robot.wrench()
        command = controller(Observation(now, robot.period_s, pose, reading.wrench))
        try:
            command = safety.check(command, joints, reading, now)
        except SafetyStop as stop:
            robot.stop()
            stop_reason = stop.reason
            break
        robot.send_twist(robot.mount.twist_to_tool(command))
        t[k], q[k], pos[k], rot[k] = now, joints, pose[:3, 3], pose[:3, :3]
        wrench[k], twist[k], ref[k] = reading.wrench, command, path.state(now)[0]
    else:
        k = n
    quat = Rotation.from_matrix(rot[:k]).as_quat() if k else np.zeros((0, 4))
    return ScanLog(t[:k], q[:k], pos[:k], quat, wrench[:k], twist[:k], ref[:k], stop_reason)
