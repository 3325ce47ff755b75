import numpy as np
import pytest

from usflow.robot.contact import ContactModel
from usflow.robot.force_feedback import ForceFeedback
from usflow.robot.frames import probe_orientation, transform
from usflow.robot.hybrid import FixedGain, NoiseAdaptiveGain, fuse, gain_from_covariance

from .conftest import flat

FF = ForceFeedback(gains=(0.5, 0.004, 0.25), desired_force_n=(0.0, -8.0, 0.0))


def test_eq_3_5_linear_velocity_along_the_probe():
    assert FF.linear_velocity_y(np.array([0.0, -8.0, 0.0])) == 0.0
    assert FF.linear_velocity_y(np.array([0.0, -5.0, 0.0])) == pytest.approx(-0.004 * 3.0)  # too light: v_y < 0 presses
    assert FF.linear_velocity_y(np.array([0.0, -10.0, 0.0])) == pytest.approx(0.008)  # too hard: retract


def test_eqs_3_6_3_7_angular_velocity_on_fixed_inputs():
    np.testing.assert_allclose(FF.angular_velocity(np.array([2.0, -8.0, 0.0])), [0, 0, 0.25 * 2.0])
    np.testing.assert_allclose(FF.angular_velocity(np.array([0.0, -8.0, 1.0])), [-0.5, 0, 0])
    np.testing.assert_allclose(FF.angular_velocity(np.array([0.0, -3.0, 0.0])), [0, 0, 0])  # ω_y is never driven


@pytest.mark.parametrize("tilt", [[0.1, 0, 0], [0, 0, -0.12], [0.05, 0, 0.08]])
def test_force_feedback_levels_a_tilted_probe(tilt):
    surface = flat()
    n = surface.normal(np.zeros(2))
    aligned = probe_orientation(n, np.array([1.0, 0, 0]))
    from scipy.spatial.transform import Rotation

    rot = aligned * Rotation.from_rotvec(tilt)  # tilted in the probe frame
    pose = transform(rot, surface.point(np.zeros(2)) - 0.004 * n)
    state = ContactModel(friction_coefficient=0.0).wrench(surface, pose)
    omega = FF.angular_velocity(state.wrench[:3])
    assert omega @ np.asarray(tilt) < 0  # rotates back towards the normal


def test_fusion_equals_eq_3_9_and_its_gain_limits():
    w_s, w_f = np.array([0.1, 0.0, -0.2]), np.array([-0.3, 0.0, 0.4])
    np.testing.assert_allclose(fuse(w_s, w_f, np.eye(3)), w_f)
    np.testing.assert_allclose(fuse(w_s, w_f, np.zeros((3, 3))), w_s)
    np.testing.assert_allclose(fuse(w_s, w_f, FixedGain(k=0.5).update(np.zeros(3), 0.002)), (w_s + w_f) / 2)
    np.testing.assert_allclose(gain_from_covariance(np.zeros((3, 3))), np.eye(3))  # R → 0: K → I
    assert np.abs(gain_from_covariance(1e9 * np.eye(3))).max() < 1e-8  # R → ∞: K → 0
    np.testing.assert_allclose(gain_from_covariance(np.eye(3)), 0.5 * np.eye(3))  # the thesis' 0.5
    with pytest.raises(ValueError, match="positive semi-definite"):
        gain_from_covariance(-np.eye(3))
    with pytest.raises(ValueError, match="k must be in"):
        FixedGain(k=1.5)


def test_noise_adaptive_gain_tracks_the_force_noise(rng):
    def final_gain(std):
        gain = NoiseAdaptiveGain(trend_s=0.2, window_s=0.5)
        for f in np.array([0.0, -8.0, 0.0]) + std * rng.standard_normal((3000, 3)):
            k = gain.update(f, 0.002)
        return k

    quiet, noisy = final_gain(0.1), final_gain(2.0)
    # R = P Σ Pᵀ with Σ ≈ σ² I: K_xx = K_zz ≈ 1 / (1 + σ²); ω_y has no measurement (K_yy = 1)
    assert quiet[0, 0] == pytest.approx(1 / (1 + 0.01), abs=0.02)
    assert noisy[2, 2] == pytest.approx(1 / (1 + 4.0), rel=0.25)
    assert noisy[0, 0] < quiet[0, 0] and quiet[1, 1] == pytest.approx(1.0)
