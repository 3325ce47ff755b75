import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usflow.robot.contact import ContactModel
from usflow.robot.frames import probe_orientation, transform
from usflow.robot.ft_sensor import FTSensor
from usflow.robot.kinematics import UR3E_JOINT_SPEED_LIMITS

from .conftest import cylinder, exact_trajectory, flat, mock_above_start, saddle

MODEL = ContactModel(stiffness_n_per_m=2000.0, damping_ns_per_m=30.0, friction_coefficient=0.1)


def _pose_at_depth(surface, depth, uv=np.zeros(2), tilt=np.zeros(3)):
    n = surface.normal(uv)
    rot = probe_orientation(n, np.array([1.0, 0.0, 0.0])) * Rotation.from_rotvec(tilt)
    return transform(rot, surface.point(uv) - depth * n)


@pytest.mark.parametrize("make", [flat, cylinder, saddle])
def test_normal_force_is_zero_out_of_contact_and_monotonic_in_penetration(make):
    surface = make()
    uv = np.array([0.01, 0.02])
    depths = np.linspace(-0.01, 0.01, 41)
    forces = np.array([MODEL.wrench(surface, _pose_at_depth(surface, d, uv)).normal_force_n for d in depths])
    assert forces[0] == 0.0  # the whole face 1 cm off the skin
    touching = forces > 0
    assert np.all(np.diff(forces[touching]) > 0) and touching[-1]
    if make is flat:
        np.testing.assert_allclose(forces, 2000.0 * np.maximum(depths, 0), atol=1e-9)  # k δ under a flat face
    if make is cylinder:  # convex: the face bears on its centre, less than k δ_centre
        assert np.all(forces[depths > 0] < 2000.0 * depths[depths > 0])


def test_contact_never_pulls_and_reports_the_force_the_probe_exerts():
    surface = flat()
    pose = _pose_at_depth(surface, 0.002)
    retracting = MODEL.wrench(surface, pose, np.array([0, 0, 1.0]))  # c δ̇ would exceed k δ
    assert retracting.normal_force_n == 0.0 and np.all(retracting.wrench == 0)
    pressed = MODEL.wrench(surface, _pose_at_depth(surface, 0.004))
    np.testing.assert_allclose(pressed.wrench[:3], [0, -8.0, 0], atol=1e-9)  # f_y = -8 N at 4 mm


def test_friction_opposes_sliding_and_tilt_moment_restores():
    surface = flat()
    sliding = MODEL.wrench(surface, _pose_at_depth(surface, 0.004), np.array([0.01, 0.0, 0.0]))
    assert sliding.wrench[0] == pytest.approx(0.1 * 8.0, rel=1e-2)  # the probe drags the skin along +x
    tilted = MODEL.wrench(surface, _pose_at_depth(surface, 0.004, tilt=np.array([0, 0, 0.02])))
    # tilted by +0.02 rad about probe z: the body turns the probe back (about -z), so the probe exerts +z on it;
    # fully in contact the moment is k w² θ / 12 (here 9 samples across w), always at most N w / 2
    assert tilted.wrench[5] == pytest.approx(2000.0 * 0.04**2 * 0.02 / 12, rel=0.3)
    edge = MODEL.wrench(surface, _pose_at_depth(surface, 0.002, tilt=np.array([0, 0, 0.3])))
    assert 0 < edge.wrench[5] <= edge.normal_force_n * 0.04 / 2


def test_ft_sensor_bias_is_removed_by_zeroing(rng):
    sensor = FTSensor(bias=(1.0, -2.0, 0.5, 0, 0, 0), white_std=0.0, contact_std_per_n=0.0)
    assert sensor.measure(np.zeros(6), 0.0, 0.002)[1] == pytest.approx(-2.0)
    sensor.zero()
    np.testing.assert_allclose(sensor.measure(np.r_[0, -8.0, 0, 0, 0, 0], 8.0, 0.002), [0, -8.0, 0, 0, 0, 0])


def test_ft_noise_grows_with_contact_force():
    sensor = FTSensor(white_std=0.1, contact_std_per_n=0.05, seed=1)
    free = np.array([sensor.measure(np.zeros(6), 0.0, 0.002)[0] for _ in range(3000)])
    pressed = np.array([sensor.measure(np.zeros(6), 10.0, 0.002)[0] for _ in range(3000)])
    assert free.std() == pytest.approx(0.1, rel=0.1)
    assert pressed.std() == pytest.approx(np.hypot(0.1, 0.5), rel=0.25)


def test_mock_integrates_the_commanded_twist():
    surface = flat()
    robot = mock_above_start(surface, exact_trajectory(surface), clearance_m=0.02, rate_hz=500)
    before = robot.probe_pose()
    twist_probe = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(100):
        robot.send_twist(robot.mount.twist_to_tool(twist_probe))
    after = robot.probe_pose()
    np.testing.assert_allclose(after[:3, 3] - before[:3, 3], 0.2 * 0.01 * before[:3, 0], atol=1e-5)
    assert robot.time_s() == pytest.approx(0.2)
    assert robot.wrench().stamp_s == pytest.approx(0.2)


def test_mock_limits_joint_speeds_and_refuses_commands_after_stop():
    surface = flat()
    robot = mock_above_start(surface, exact_trajectory(surface), clearance_m=0.05)
    q0 = robot.joint_positions()
    robot.send_twist(np.array([0, 0, 0, 0, 0, 100.0]))  # 100 rad/s about the flange axis
    assert np.all(np.abs(robot.joint_positions() - q0) <= UR3E_JOINT_SPEED_LIMITS * robot.period_s + 1e-12)
    robot.stop()
    with pytest.raises(RuntimeError, match="stopped"):
        robot.send_twist(np.zeros(6))
    with pytest.raises(ValueError, match="rate_hz must be in"):
        mock_above_start(surface, exact_trajectory(surface), rate_hz=1000)


def test_surface_normals_and_penetration():
    c = cylinder()
    uv = np.array([[0.0, 0.0], [0.01, 0.04]])
    n = c.normal(uv)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(n[1], [0, 0.04 / 0.08, np.sqrt(1 - 0.25)], atol=1e-12)  # radial on the cylinder
    depth, _ = c.penetration(c.point(uv) - 0.003 * n)
    np.testing.assert_allclose(depth, 0.003, atol=1e-6)
    assert c.penetration(np.array([0.0, 1.0, 0.0]))[0] == -np.inf  # off the body
    with pytest.raises(ValueError, match="half_extent_m\\[1\\] must be in"):
        type(c)(name="x", radius_m=0.05, origin_m=(0, 0, 0), half_extent_m=(0.1, 0.06),
                landmarks_uv={"start": [0, 0], "goal": [0, 0.01]})
