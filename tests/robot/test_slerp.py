import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from usflow.robot.slerp import SlerpReference
from usflow.robot.trajectories import Trajectory

Q0 = Rotation.from_euler("xyz", [10, -20, 30], degrees=True)
QT = Rotation.from_euler("xyz", [-40, 25, 80], degrees=True)
P0, PT = np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.02, -0.01])


def _two_pose(q_goal=QT.as_quat()):
    return Trajectory(np.stack((P0, PT)), np.stack((Q0.as_quat(), q_goal)))


@pytest.mark.parametrize("r", [0.0, 0.1, 0.37, 0.5, 0.9, 1.0])
def test_orientation_matches_scipy_slerp_and_eq_3_2(r):
    ref = SlerpReference(_two_pose())
    p = P0 + r * (PT - P0)
    assert ref.progress(p)[0] == pytest.approx(r)
    got = ref.orientation(p)[0]
    expected = Slerp([0, 1], Rotation.concatenate([Q0, QT]))(r)
    assert (got.inv() * expected).magnitude() < 1e-9
    # Eq 3.2 with the half angle Ω = acos(q0 · qT) (scalar-last quaternions, same hemisphere)
    q0, qt = Q0.as_quat(), QT.as_quat()
    qt = qt if q0 @ qt >= 0 else -qt
    omega = np.arccos(q0 @ qt)
    formula = (q0 * np.sin((1 - r) * omega) + qt * np.sin(r * omega)) / np.sin(omega)
    assert (got.inv() * Rotation.from_quat(formula)).magnitude() < 1e-9


def test_double_cover_gives_the_same_interpolation():
    plus, minus = SlerpReference(_two_pose(QT.as_quat())), SlerpReference(_two_pose(-QT.as_quat()))
    for r in (0.2, 0.6):
        p = P0 + r * (PT - P0)
        assert (plus.orientation(p)[0].inv() * minus.orientation(p)[0]).magnitude() < 1e-9
    # and the shorter arc is taken: the midpoint is half the relative rotation away from q0
    mid = plus.orientation((P0 + PT) / 2)[0]
    assert (Q0.inv() * mid).magnitude() == pytest.approx((Q0.inv() * QT).magnitude() / 2)


def test_progress_off_the_segment_uses_distances_to_start_and_goal():
    ref = SlerpReference(_two_pose())
    off = P0 + 0.25 * (PT - P0) + np.array([0, 0, 0.03])
    d0, d1 = np.linalg.norm(off - P0), np.linalg.norm(off - PT)
    assert ref.progress(off)[0] == pytest.approx(d0 / (d0 + d1))


def test_step_gives_eq_3_3_3_4_angular_velocity_and_the_reference():
    traj = Trajectory(np.array([[0, 0, 0], [0.05, 0, 0], [0.1, 0.01, 0]]),
                      Rotation.from_euler("xyz", [[0, 0, 0], [20, 5, -10], [30, 40, 0]], degrees=True).as_quat())
    ref = SlerpReference(traj)
    dt = 0.002
    p1, p2 = traj.positions[1], traj.positions[2]
    pairs = [(np.array([0.01, 0, 0]), np.array([0.0102, 0, 0])),  # inside the first segment
             (np.array([0.0499, 0, 0]), p1 + 0.002 * (p2 - p1))]  # across the middle waypoint
    for pa, pb in pairs:
        rot, omega = ref.step(pa, pb, dt)
        qa, qb = ref.orientation(np.stack((pa, pb)))
        np.testing.assert_allclose(rot, qa.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(omega, (qa.inv() * qb).as_rotvec() / dt, atol=1e-9)


def test_bad_inputs():
    with pytest.raises(ValueError, match="dt must be positive"):
        SlerpReference(_two_pose()).step(P0, PT, 0.0)
    with pytest.raises(ValueError, match="quaternions must have shape"):
        Trajectory(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], np.ones((3, 4)))
