"""The flow convention: warp, compose, Jacobian determinant, errors."""

import numpy as np
import pytest
import torch

from usflow.flow import (
    compose,
    relative_flow,
    flow_to_color,
    flow_to_numpy,
    flow_to_torch,
    jacobian_determinant,
    warp,
)


def _translation(h, w, dx, dy):
    flow = np.zeros((h, w, 2), np.float32)
    flow[..., 0], flow[..., 1] = dx, dy
    return flow


def test_warp_recovers_integer_translation_exactly_numpy():
    rng = np.random.default_rng(0)
    img = rng.random((64, 80)).astype(np.float32)
    out = warp(img, _translation(64, 80, 3, -2))
    # out(y, x) = img(y - 2, x + 3) away from the border
    np.testing.assert_allclose(out[2:, :77], img[:-2, 3:], atol=1e-5)


def test_warp_subpixel_translation_is_bilinear():
    img = np.tile(np.arange(32, dtype=np.float32), (16, 1))  # a horizontal ramp
    out = warp(img, _translation(16, 32, 0.25, 0.0))
    np.testing.assert_allclose(out[:, :30], img[:, :30] + 0.25, atol=1e-5)


def test_warp_torch_matches_numpy_and_is_differentiable():
    rng = np.random.default_rng(1)
    img = rng.random((24, 40)).astype(np.float32)
    flow = (rng.standard_normal((24, 40, 2)) * 2).astype(np.float32)
    ref = warp(img, flow)
    t_flow = flow_to_torch(flow)[None].requires_grad_(True)
    out = warp(torch.from_numpy(img)[None, None], t_flow)
    np.testing.assert_allclose(out[0, 0].detach().numpy(), ref, atol=1e-5)
    out.sum().backward()
    assert t_flow.grad is not None and t_flow.grad.abs().sum() > 0


def test_warp_nearest_keeps_labels_and_dtype():
    mask = np.zeros((32, 32), np.uint8)
    mask[10:20, 10:20] = 2
    out = warp(mask, _translation(32, 32, 0.4, 5.0), mode="nearest")
    assert out.dtype == np.uint8 and set(np.unique(out)) <= {0, 2}
    np.testing.assert_array_equal(out[5:15, 10:20], 2)


def test_border_padding_repeats_edge():
    img = np.tile(np.arange(8, dtype=np.float32), (8, 1))
    out = warp(img, _translation(8, 8, 100.0, 0.0))
    np.testing.assert_allclose(out, 7.0)


def test_compose_of_translations_adds_and_matches_sequential_warp():
    rng = np.random.default_rng(2)
    h, w = 48, 48
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    a = np.stack([2 * np.sin(yy / 9), 1.5 * np.cos(xx / 7)], -1).astype(np.float32)
    b = np.stack([1.2 * np.cos(yy / 11), -np.sin(xx / 8)], -1).astype(np.float32)
    i0 = rng.random((h, w)).astype(np.float32)
    i0 = np.asarray(torch.nn.functional.avg_pool2d(torch.from_numpy(i0)[None], 5, 1, 2)[0])
    i2_seq = warp(warp(i0, a), b)
    i2_comp = warp(i0, compose(a, b))
    inner = (slice(6, -6), slice(6, -6))
    assert np.abs(i2_seq - i2_comp)[inner].mean() < 0.01
    np.testing.assert_allclose(compose(_translation(8, 8, 1, 2), _translation(8, 8, 3, -1)), _translation(8, 8, 4, 1))


def test_jacobian_determinant_of_scaling_and_folding():
    h, w = 16, 16
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    scale = np.stack([0.5 * xx, -0.25 * yy], -1)  # x -> 1.5 x, y -> 0.75 y
    np.testing.assert_allclose(jacobian_determinant(scale), 1.5 * 0.75, rtol=1e-5)
    fold = np.stack([-2.0 * xx, 0 * yy], -1)  # x -> -x: mirror, det = -1
    assert (jacobian_determinant(fold) < 0).all()
    torch_det = jacobian_determinant(flow_to_torch(scale)[None])
    assert torch_det.shape == (1, h, w)


def test_layout_round_trip_and_color():
    flow = np.random.default_rng(3).standard_normal((10, 12, 2)).astype(np.float32)
    assert flow_to_torch(flow).shape == (2, 10, 12)
    np.testing.assert_array_equal(flow_to_numpy(flow_to_torch(flow)), flow)
    color = flow_to_color(flow)
    assert color.shape == (10, 12, 3) and color.dtype == np.uint8


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match=r"\(H, W, 2\)"):
        warp(np.zeros((8, 8)), np.zeros((8, 8, 3)))
    with pytest.raises(ValueError, match="same B, H, W"):
        warp(torch.zeros(1, 1, 8, 8), torch.zeros(1, 2, 8, 9))
    with pytest.raises(TypeError, match="numpy arrays or both torch tensors"):
        warp(np.zeros((8, 8)), torch.zeros(2, 8, 8))
    with pytest.raises(ValueError, match="mode"):
        warp(np.zeros((8, 8)), np.zeros((8, 8, 2)), mode="cubic")


def test_relative_flow_inverts_compose():
    h, w = 40, 40
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    a = np.stack([1.5 * np.sin(yy / 10), 1.0 * np.cos(xx / 9)], -1).astype(np.float32)
    v_true = np.stack([0.8 * np.cos(yy / 12), -1.2 * np.sin(xx / 11)], -1).astype(np.float32)
    b = compose(a, v_true)
    v = relative_flow(a, b)
    inner = (slice(4, -4), slice(4, -4))
    assert np.abs(v - v_true)[inner].max() < 0.02


def test_flow_colors_share_one_scale():
    small = np.zeros((4, 4, 2), np.float32)
    small[..., 0] = 1.0
    alone = flow_to_color(small)
    with_big, _ = flow_to_color(small, small * 10)
    assert alone.shape == (4, 4, 3)
    # alone, the flow is the saturated maximum; next to a 10x larger flow it is paler (closer to white)
    assert with_big.astype(int).sum() > alone.astype(int).sum()


def test_undefined_ground_truth_is_drawn_black():
    flow = np.ones((8, 8, 2), np.float32)
    flow[2:4, 2:4] = np.nan  # e.g. under a needle shaft
    img = flow_to_color(flow)
    assert (img[2:4, 2:4] == 0).all() and (img[5:, 5:] > 0).any() and img.dtype == np.uint8
