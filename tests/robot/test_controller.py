import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usflow.robot.controller import HoldController, Observation, PathReference, ScanController, orientation_error
from usflow.robot.force_feedback import ForceFeedback
from usflow.robot.frames import transform
from usflow.robot.hybrid import FixedGain
from usflow.robot.trajectories import Trajectory

TRAJ = Trajectory(np.array([[0.0, 0, 0], [0.1, 0, 0]]),
                  Rotation.from_euler("xyz", [[0, 0, 0], [0, 0, 30]], degrees=True).as_quat())
FF = ForceFeedback(gains=(0.5, 0.004, 0.5))


def _obs(t, position, rotation=Rotation.identity(), force=(0.0, -8.0, 0.0)):
    return Observation(t, 0.002, transform(rotation, np.asarray(position, dtype=float)), np.r_[force, 0, 0, 0])


def test_path_reference_holds_then_moves_at_constant_speed():
    path = PathReference(TRAJ, speed_m_s=0.01, hold_s=1.0)
    p, v = path.state(0.5)
    np.testing.assert_allclose(p, TRAJ.positions[0])
    np.testing.assert_allclose(v, 0)
    p, v = path.state(3.0)
    np.testing.assert_allclose(p, [0.02, 0, 0])
    np.testing.assert_allclose(v, [0.01, 0, 0])
    np.testing.assert_allclose(path.state(100.0)[0], TRAJ.positions[-1])


def test_slerp_controller_tracks_position_and_feeds_forward_the_reference_rate():
    ctrl = ScanController(name="s", orientation="slerp", force=FF, orientation_gain_per_s=0.0)
    ctrl.reset(PathReference(TRAJ, speed_m_s=0.01))
    twist = ctrl(_obs(1.0, [0.01, 0.0, 0.001], force=(0.0, -6.0, 0.0)))
    assert twist[0] == pytest.approx(0.01, abs=1e-9)  # on the reference: feed-forward only
    assert twist[2] == pytest.approx(-5.0 * 0.001)  # z error corrected at 5 /s
    assert twist[1] == pytest.approx(FF.linear_velocity_y(np.array([0, -6.0, 0])))  # y from Eq 3.5
    # on the path at the desired force: the reference turns 30° about z over 0.1 m, at 0.01 m/s
    twist = ctrl(_obs(1.0, [0.01, 0.0, 0.0]))
    assert twist[5] == pytest.approx(np.deg2rad(30) / 10, rel=1e-6)
    assert twist[4] == 0.0  # ω_y = 0


def test_orientation_modes_use_their_equations():
    ff_only = ScanController(name="f", orientation="ff", force=FF)
    hybrid = ScanController(name="h", orientation="hybrid", force=FF, gain=FixedGain(k=0.5), orientation_gain_per_s=0.0)
    slerp = ScanController(name="s", orientation="slerp", force=FF, orientation_gain_per_s=0.0)
    for c in (ff_only, hybrid, slerp):
        c.reset(PathReference(TRAJ, speed_m_s=0.01))
    obs = _obs(1.0, [0.01, 0.0, 0.0], force=(1.0, -8.0, 0.5))
    w_ff, w_h, w_s = ff_only(obs)[3:], hybrid(obs)[3:], slerp(obs)[3:]
    np.testing.assert_allclose(w_ff, FF.angular_velocity(np.array([1.0, -8.0, 0.5])))
    np.testing.assert_allclose(w_h, (w_ff + w_s) / 2)


def test_orientation_tracking_term_pulls_back_to_the_reference():
    ctrl = ScanController(name="s", orientation="slerp", force=FF, orientation_gain_per_s=4.0)
    ctrl.reset(PathReference(TRAJ, speed_m_s=0.0))
    tilted = Rotation.from_rotvec([0.05, 0, 0])
    assert ctrl(_obs(0.0, [0, 0, 0], tilted))[3] == pytest.approx(-4.0 * np.sin(0.05), rel=1e-6)
    np.testing.assert_allclose(orientation_error(np.eye(3), tilted.as_matrix()), [np.sin(0.05), 0, 0], atol=1e-12)


def test_force_off_presses_below_the_reference_and_hold_is_still():
    ctrl = ScanController(name="p", orientation="slerp", force=None, press_depth_m=0.004, orientation_gain_per_s=0.0)
    ctrl.reset(PathReference(TRAJ, speed_m_s=0.0))
    assert ctrl(_obs(0.0, [0, 0, 0]))[1] == pytest.approx(-5.0 * 0.004)  # towards -y (into the body)
    np.testing.assert_allclose(HoldController(name="h")(_obs(0.0, [0, 0, 0])), np.zeros(6))


def test_invalid_combinations_are_refused():
    with pytest.raises(ValueError, match="needs force feedback"):
        ScanController(name="x", orientation="ff")
    with pytest.raises(ValueError, match="gain must be given"):
        ScanController(name="x", orientation="hybrid", force=FF)
    with pytest.raises(ValueError, match="orientation must be"):
        ScanController(name="x", orientation="pid", force=FF)
    with pytest.raises(RuntimeError, match="reset"):
        ScanController(name="x", orientation="ff", force=FF)(_obs(0.0, [0, 0, 0]))
