import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from usflow.robot.kinematics import UR3E_DH, UR3E_JOINT_SPEED_LIMITS, Kinematics

KIN = Kinematics()
D, A = UR3E_DH.d, UR3E_DH.a


def test_forward_at_zero_matches_hand_computation():
    # q = 0: every Rz is the identity, the α sum is π/2, so R = Rx(π/2); the offsets follow
    # x: a2 + a3, y: −d4 (z after Rx(π/2)) − d6 (z after Rx(π/2)·Rx(π/2)·Rx(−π/2)), z: d1 − d5.
    pose = KIN.forward(np.zeros(6))
    np.testing.assert_allclose(pose[:3, 3], [A[1] + A[2], -(D[3] + D[5]), D[0] - D[4]], atol=1e-12)
    np.testing.assert_allclose(pose[:3, :3], Rotation.from_euler("x", 90, degrees=True).as_matrix(), atol=1e-12)


def test_forward_with_base_turned_quarter_turn():
    # joint 1 rotates the whole arm about base z: (x, y) -> (-y, x), orientation Rz(90°) R0
    zero, turned = KIN.forward(np.zeros(6)), KIN.forward(np.array([np.pi / 2, 0, 0, 0, 0, 0]))
    rz = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    np.testing.assert_allclose(turned[:3, 3], rz @ zero[:3, 3], atol=1e-12)
    np.testing.assert_allclose(turned[:3, :3], rz @ zero[:3, :3], atol=1e-12)


def _finite_difference_jacobian(q, eps=1e-6):
    base = KIN.forward(q)
    jac = np.zeros((6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        plus, minus = KIN.forward(q + dq), KIN.forward(q - dq)
        jac[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * eps)
        rel = Rotation.from_matrix(plus[:3, :3] @ minus[:3, :3].T).as_rotvec()
        jac[3:, i] = rel / (2 * eps)
    return jac, base


@pytest.mark.parametrize("q", [[0.3, -1.2, 1.5, -1.1, -1.4, 0.4], [-0.6, -1.5, 2.0, -1.5, -1.0, -0.8]])
def test_jacobian_matches_finite_differences_in_base_and_tool_frames(q):
    q = np.array(q)
    fd, pose = _finite_difference_jacobian(q)
    np.testing.assert_allclose(KIN.jacobian(q, "base"), fd, atol=1e-6)
    rt = pose[:3, :3].T
    np.testing.assert_allclose(KIN.jacobian(q, "tool"), np.vstack((rt @ fd[:3], rt @ fd[3:])), atol=1e-6)


def test_determinant_vanishes_at_elbow_and_wrist_singularities():
    assert KIN.manipulability(np.zeros(6)) < 1e-12  # q = 0: arm stretched, elbow singular
    assert KIN.manipulability(np.array([0.2, -1.0, 1.2, -0.5, 0.0, 0.3])) < 1e-12  # q5 = 0: wrist axes 4, 6 align
    assert KIN.manipulability(np.array([0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0])) > 0.1


def test_shoulder_singularity_is_where_the_wrist_point_crosses_the_base_plane():
    def det(q2):
        return np.linalg.det(KIN.jacobian(np.array([0.0, q2, 1.0, 0.3, 1.0, 0.0])))

    root = brentq(det, -2.6, -1.8)
    q = np.array([0.0, root, 1.0, 0.3, 1.0, 0.0])
    assert KIN.manipulability(q) < 1e-12
    assert abs(KIN.frames(q)[5][0, 3]) < 1e-9  # frame-5 origin in the base y-z plane (q1 = 0)


def test_resolved_rate_realises_the_twist_and_respects_speed_limits():
    q = np.array([0.3, -1.2, 1.5, -1.1, -1.4, 0.4])
    twist = np.array([0.01, -0.02, 0.005, 0.05, 0.0, -0.1])
    qdot = KIN.joint_velocities(q, twist, "tool")
    np.testing.assert_allclose(KIN.jacobian(q, "tool") @ qdot, twist, atol=1e-12)
    fast = KIN.joint_velocities(q, 1000 * twist, "tool")
    assert np.max(np.abs(fast) / UR3E_JOINT_SPEED_LIMITS) == pytest.approx(1.0)
    np.testing.assert_allclose(fast / np.linalg.norm(fast), qdot / np.linalg.norm(qdot), atol=1e-12)


def test_inverse_kinematics_round_trip_and_unreachable_pose():
    q = np.array([0.3, -1.2, 1.5, -1.1, -1.4, 0.4])
    target = KIN.forward(q)
    np.testing.assert_allclose(KIN.forward(KIN.inverse(target, q + 0.1)), target, atol=1e-8)
    far = target.copy()
    far[:3, 3] = [2.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="not reachable"):
        KIN.inverse(far, q)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="q must be 6 finite joint angles"):
        KIN.forward(np.zeros(5))
    with pytest.raises(ValueError, match="frame must be 'base' or 'tool'"):
        KIN.jacobian(np.zeros(6), "world")
    with pytest.raises(ValueError, match="twist must be 6 finite"):
        KIN.joint_velocities(np.ones(6), np.zeros(3))
