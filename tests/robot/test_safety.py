import numpy as np
import pytest

from usflow.robot.controller import PathReference, ScanController
from usflow.robot.force_feedback import ForceFeedback
from usflow.robot.interface import WrenchReading
from usflow.robot.loop import run_scan
from usflow.robot.safety import SafetyLimits, SafetyMonitor, SafetyStop

from .conftest import exact_trajectory, flat, mock_above_start

Q_OK = np.array([0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0])
MONITOR = SafetyMonitor(limits=SafetyLimits(max_force_n=25.0, stale_after_s=0.05, min_manipulability=0.01,
                                            max_linear_m_s=0.05, max_angular_rad_s=0.5))


def _reading(force=(0.0, -8.0, 0.0), stamp=1.0):
    return WrenchReading(np.r_[force, 0.0, 0.0, 0.0], stamp)


def test_force_limit_stops():
    with pytest.raises(SafetyStop, match="exceeds max_force_n") as stop:
        MONITOR.check(np.zeros(6), Q_OK, _reading((3.0, -25.0, 0.0)), 1.0)
    assert stop.value.reason == "force"
    MONITOR.check(np.zeros(6), Q_OK, _reading((0.0, -24.0, 0.0)), 1.0)  # below the limit: passes


def test_watchdog_stops_on_stale_readings():
    MONITOR.check(np.zeros(6), Q_OK, _reading(stamp=0.96), 1.0)
    with pytest.raises(SafetyStop, match="old") as stop:
        MONITOR.check(np.zeros(6), Q_OK, _reading(stamp=0.9), 1.0)
    assert stop.value.reason == "stale"


def test_singular_configuration_is_refused():
    with pytest.raises(SafetyStop, match="min_manipulability") as stop:
        MONITOR.check(np.zeros(6), np.zeros(6), _reading(), 1.0)
    assert stop.value.reason == "singularity"


def test_twist_is_scaled_into_the_limits_keeping_its_direction():
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.2, 0.0])
    out = MONITOR.check(twist, Q_OK, _reading(), 1.0)
    np.testing.assert_allclose(out, twist / 2)
    np.testing.assert_allclose(MONITOR.check(twist / 10, Q_OK, _reading(), 1.0), twist / 10)


def _controller():
    return ScanController(name="ff", orientation="ff", force=ForceFeedback())


def test_scan_stops_when_the_sensor_goes_silent():
    surface = flat()
    traj = exact_trajectory(surface)
    robot = mock_above_start(surface, traj, sensor_freeze_after_s=0.2)
    log = run_scan(robot, _controller(), PathReference(traj, speed_m_s=0.01), duration_s=1.0)
    assert log.stop_reason == "stale"
    assert 0.2 < log.t_s[-1] < 0.3
    with pytest.raises(RuntimeError, match="stopped"):
        robot.send_twist(np.zeros(6))


def test_scan_stops_when_pressing_too_hard():
    surface = flat()
    traj = exact_trajectory(surface)
    robot = mock_above_start(surface, traj)
    pushing = ScanController(name="push", orientation="slerp", force=None, press_depth_m=0.03)  # 60 N if reached
    log = run_scan(robot, pushing, PathReference(traj, speed_m_s=0.0), duration_s=2.0)
    assert log.stop_reason == "force"
    assert np.linalg.norm(log.wrench[-1, :3]) < 26.0
