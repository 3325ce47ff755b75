"""Classical baselines recover a known smooth deformation in the project's convention."""

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.baselines import DISRegistrar, FarnebackRegistrar, IdentityRegistrar, VariationalRefinementRegistrar
from usflow.flow import flow_to_numpy, warp

from ..conftest import smooth_field


@pytest.mark.parametrize("registrar", [FarnebackRegistrar(), DISRegistrar()], ids=["farneback", "dis"])
def test_recovers_smooth_deformation(registrar):
    rng = np.random.default_rng(4)
    ref = gaussian_filter(rng.random((96, 96)), 1.5)
    ref = ((ref - ref.min()) / np.ptp(ref)).astype(np.float32)
    gt = smooth_field(96, rng, amplitude=3.0)
    deformed = warp(ref, gt)
    flow = flow_to_numpy(registrar(torch.from_numpy(deformed)[None, None], torch.from_numpy(ref)[None, None]))[0]
    inner = (slice(8, -8), slice(8, -8))
    err = np.linalg.norm(flow - gt, axis=-1)[inner].mean()
    identity_err = np.linalg.norm(gt, axis=-1)[inner].mean()
    assert err < 0.25 * identity_err


def test_identity_is_zero_and_bad_presets_fail():
    assert not IdentityRegistrar()(torch.rand(2, 1, 16, 16), torch.rand(2, 1, 16, 16)).any()
    with pytest.raises(ValueError, match="preset"):
        DISRegistrar(preset="slowest")
    with pytest.raises(ValueError, match="poly_n"):
        FarnebackRegistrar(poly_n=9)


def test_dis_variational_smoothness_weight():
    """A larger variational weight gives a smoother DIS flow on a noisy pair; bad values fail clearly."""
    rng = np.random.default_rng(5)
    ref = gaussian_filter(rng.random((96, 96)), 1.0)
    ref = ((ref - ref.min()) / np.ptp(ref)).astype(np.float32)
    gt = smooth_field(96, rng, amplitude=3.0)
    deformed = np.clip(warp(ref, gt) + rng.normal(0, 0.02, ref.shape), 0, 1).astype(np.float32)
    pair = torch.from_numpy(deformed)[None, None], torch.from_numpy(ref)[None, None]
    roughness = lambda f: float((f[..., 2:] - 2 * f[..., 1:-1] + f[..., :-2]).abs().mean())  # noqa: E731
    default, smooth = DISRegistrar()(*pair), DISRegistrar(variational_alpha=200.0, variational_iterations=10)(*pair)
    assert roughness(smooth) < 0.8 * roughness(default)
    with pytest.raises(ValueError, match="variational_alpha"):
        DISRegistrar(variational_alpha=0)
    with pytest.raises(ValueError, match="variational_iterations"):
        DISRegistrar(variational_iterations=-1)
    with pytest.raises(ValueError, match="finest_scale"):
        DISRegistrar(finest_scale=-1)
    assert DISRegistrar(finest_scale=0)._new_dis().getFinestScale() == 0


def test_dis_without_a_warm_start_does_not_depend_on_earlier_calls():
    """OpenCV's DIS object, once given an initial flow, reuses its last flow on later calls without one; each pair
    gets its own, so a registrar's cold result is the same before and after a warm-started call."""
    rng = np.random.default_rng(8)
    ref = (gaussian_filter(rng.random((96, 96)), 1.5) * 255 * 3).clip(0, 255).astype(np.uint8)
    deformed = np.roll(ref, (7, -9), axis=(0, 1))
    dis = DISRegistrar()
    cold = dis.register_pair(deformed, ref)
    dis.register_pair(deformed, ref, np.full((96, 96, 2), 5.0, np.float32))
    np.testing.assert_array_equal(dis.register_pair(deformed, ref), cold)


def test_variational_refinement_moves_a_close_flow_towards_the_truth():
    """Started from the true flow plus a 1.5 px offset, the refinement ends closer to the truth; a weight or
    iteration count out of range fails clearly."""
    rng = np.random.default_rng(6)
    ref = gaussian_filter(rng.random((96, 96)), 1.5)
    ref = ((ref - ref.min()) / np.ptp(ref)).astype(np.float32)
    gt = smooth_field(96, rng, amplitude=3.0)
    deformed = warp(ref, gt)
    start = gt + np.array([1.5, -1.0], np.float32)
    pair = torch.from_numpy(deformed)[None, None], torch.from_numpy(ref)[None, None]
    start_t = torch.from_numpy(start).permute(2, 0, 1)[None].contiguous()
    refined = flow_to_numpy(VariationalRefinementRegistrar(iterations=10)(*pair, flow_init=start_t))[0]
    inner = (slice(8, -8), slice(8, -8))
    err = lambda f: np.linalg.norm(f - gt, axis=-1)[inner].mean()  # noqa: E731
    assert err(refined) < 0.5 * err(start)
    assert np.abs(flow_to_numpy(start_t)[0] - start).max() == 0  # the warm start is not changed in place
    with pytest.raises(ValueError, match="alpha, delta, gamma"):
        VariationalRefinementRegistrar(alpha=-1.0)
    with pytest.raises(ValueError, match="iterations"):
        VariationalRefinementRegistrar(iterations=0)
