"""The ur_rtde adapter's translations, with a recording fake in place of the robot (ur_rtde is not needed)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usflow.robot.frames import ProbeMount, transform
from usflow.robot.ur_rtde_adapter import (URRTDERobot, flange_twist_to_base, matrix_to_ur_pose, tcp_wrench_to_probe,
                                          ur_pose_to_matrix)

TOOL = transform(Rotation.from_euler("xyz", [180, 0, 90], degrees=True), np.array([-0.3, -0.13, 0.3]))


def test_axis_angle_poses_round_trip():
    pose = np.array([-0.3, -0.13, 0.3, 0.0, 3.0, 0.4])
    np.testing.assert_allclose(ur_pose_to_matrix(pose)[:3, :3], Rotation.from_rotvec([0.0, 3.0, 0.4]).as_matrix())
    back = matrix_to_ur_pose(ur_pose_to_matrix(pose))
    np.testing.assert_allclose(ur_pose_to_matrix(back), ur_pose_to_matrix(pose), atol=1e-12)
    with pytest.raises(ValueError, match=r"\[x, y, z, rx, ry, rz\]"):
        ur_pose_to_matrix(np.zeros(7))


def test_flange_twist_goes_to_base_coordinates():
    out = flange_twist_to_base(np.array([0.0, 0.0, 0.01, 0.1, 0.0, 0.0]), TOOL)
    np.testing.assert_allclose(out[:3], TOOL[:3, 2] * 0.01, atol=1e-12)
    np.testing.assert_allclose(out[3:], TOOL[:3, 0] * 0.1, atol=1e-12)


def test_tcp_wrench_becomes_the_probe_wrench_at_the_face():
    mount = ProbeMount()
    probe = mount.probe_pose(TOOL)
    # the body pushes the probe back along its axis (+y_probe) with 8 N: UR reports +8 N along y_probe in base
    reported = np.r_[8.0 * probe[:3, 1], 0.0, 0.0, 0.0]
    np.testing.assert_allclose(tcp_wrench_to_probe(reported, TOOL, mount), [0, -8.0, 0, 0, 0, 0], atol=1e-12)
    # a lateral 1 N at the face reads, at the flange 0.12 m away, as a moment; at the face it is gone again
    lateral = 1.0 * probe[:3, 0]
    moment_at_flange = np.cross(probe[:3, 3] - TOOL[:3, 3], lateral)
    np.testing.assert_allclose(tcp_wrench_to_probe(np.r_[lateral, moment_at_flange], TOOL, mount, wrench_sign=1.0),
                               [1.0, 0, 0, 0, 0, 0], atol=1e-12)


class _Fake:
    """Records the ur_rtde calls of the adapter."""

    def __init__(self):
        self.calls, self.stamp = [], 1.0

    def __getattr__(self, name):
        def call(*args):
            self.calls.append((name, args))
            return {"getActualTCPPose": matrix_to_ur_pose(TOOL).tolist(), "getActualTCPForce": [0.0] * 6,
                    "getActualQ": [0.1] * 6, "getTimestamp": self.stamp, "initPeriod": 7}.get(name)
        return call


def test_robot_adapter_drives_speedl_and_watches_the_stamp():
    fake = _Fake()
    robot = URRTDERobot(host="unused", control=fake, receive=fake, rate_hz=500)
    assert ("setTcp", ([0.0] * 6,)) in fake.calls
    robot.send_twist(np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0]))
    name, (speed, acc, period) = next(c for c in fake.calls if c[0] == "speedL")
    np.testing.assert_allclose(speed[:3], TOOL[:3, 2] * 0.01, atol=1e-12)
    assert period == pytest.approx(0.002) and ("waitPeriod", (7,)) in fake.calls
    first = robot.wrench().stamp_s
    assert robot.wrench().stamp_s == first  # same RTDE packet: the reading ages
    fake.stamp = 1.002
    assert robot.wrench().stamp_s > first
    robot.zero_wrench()
    robot.stop()
    assert ("zeroFtSensor", ()) in fake.calls and ("speedStop", ()) in fake.calls
    with pytest.raises(RuntimeError, match="stopped"):
        robot.send_twist(np.zeros(6))


def test_missing_ur_rtde_gives_an_install_hint():
    """ur_rtde is an optional extra; without it the adapter says how to install it."""
    try:
        import rtde_control  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"usflow\[robot\]"):
            URRTDERobot(host="127.0.0.1")
    else:
        pytest.skip("ur_rtde is installed here")
