import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from usflow.robot.frames import ProbeMount, adjoint, cross, invert, probe_orientation, skew, transform


def _twist_matrix(twist):
    out = np.zeros((4, 4))
    out[:3, :3], out[:3, 3] = skew(twist[3:]), twist[:3]
    return out


def test_adjoint_maps_body_twists_like_the_rigid_motion():
    # frame b moving with body twist ξ_b is, seen from frame a, the motion a_T_b expm(ξ_b dt) b_T_a = expm(ξ_a dt)
    a_T_b = transform(Rotation.from_euler("xyz", [0.3, -0.5, 1.1]), np.array([0.1, -0.2, 0.3]))
    xi_b = np.array([0.02, -0.01, 0.03, 0.2, -0.4, 0.1])
    dt = 1e-6
    lhs = a_T_b @ expm(_twist_matrix(xi_b) * dt) @ invert(a_T_b)  # the motion in frame a
    xi_a = adjoint(a_T_b) @ xi_b
    np.testing.assert_allclose(lhs, expm(_twist_matrix(xi_a) * dt), atol=1e-12)


def test_eq_3_10_probe_rotation_moves_the_flange_around_the_probe_tip():
    mount = ProbeMount()
    omega_z = 0.5
    tool = mount.twist_to_tool(np.array([0, 0, 0, 0, 0, omega_z]))  # pure rotation about probe z
    # the flange sits 0.12 m behind the tip (r, in probe coordinates): it moves with ω × r
    r_probe = invert(mount.tool_T_probe)[:3, 3]
    np.testing.assert_allclose(r_probe, [0, 0.12, 0], atol=1e-12)
    rot = mount.tool_T_probe[:3, :3]
    np.testing.assert_allclose(tool[:3], rot @ cross(np.array([0, 0, omega_z]), r_probe), atol=1e-12)
    np.testing.assert_allclose(tool[3:], rot @ np.array([0, 0, omega_z]), atol=1e-12)
    assert np.linalg.norm(tool[:3]) == pytest.approx(0.12 * omega_z)


def test_default_mount_points_the_probe_along_the_flange_z_axis():
    mount = ProbeMount()
    probe = mount.probe_pose(np.eye(4))
    np.testing.assert_allclose(-probe[:3, 1], [0, 0, 1], atol=1e-12)  # probe points along -y
    np.testing.assert_allclose(probe[:3, 3], [0, 0, 0.12], atol=1e-12)
    np.testing.assert_allclose(mount.tool_pose(probe), np.eye(4), atol=1e-12)


def test_probe_orientation_axes_and_errors():
    n = np.array([0.0, 0.6, 0.8])
    rot = probe_orientation(n, np.array([1.0, 0.0, 0.0])).as_matrix()
    np.testing.assert_allclose(rot[:, 1], n, atol=1e-12)
    np.testing.assert_allclose(rot[:, 0], [1, 0, 0], atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="must not be parallel"):
        probe_orientation(n, n)
    with pytest.raises(ValueError, match="probe_twist must have shape"):
        ProbeMount().twist_to_tool(np.zeros(3))
