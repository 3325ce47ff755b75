"""Phy-UGen's losses (Eqs 5.2-5.5) against a hand computation, and their weights."""

import pytest
import torch

from usflow.losses.similarity import ms_ssim_loss
from usflow.losses.smoothness import second_order_smoothness
from usflow.losses.synthesis import SynthesisLoss


def _batch(seed=0, b=2, t=3, size=64):
    g = torch.Generator().manual_seed(seed)
    images = torch.nn.functional.avg_pool2d(torch.rand(b * t, 1, size, size, generator=g), 5, 1, 2).view(b, t, 1, size, size)
    flows = torch.randn(b, t, 2, size, size, generator=g)
    return images, flows


def _flat(x):
    return x.flatten(0, 1)


def test_the_terms_equal_a_hand_computation():
    target, target_flows = _batch(0)
    images, flows = _batch(1)
    warped = target * 0.9
    loss = SynthesisLoss(alpha=0.3, beta=0.6, gamma=0.8, flow_weight=0.5)
    terms = loss(target, target_flows, images, warped, flows)
    ssim_i, ssim_w = ms_ssim_loss(_flat(images), _flat(target)), ms_ssim_loss(_flat(warped), _flat(target))
    mse_i, mse_w = (images - target).square().mean(), (warped - target).square().mean()
    image = 0.3 * (0.6 * ssim_i + 0.4 * mse_i) + 0.7 * (0.6 * ssim_w + 0.4 * mse_w)
    flow = 0.8 * (flows - target_flows).square().mean() + 0.2 * second_order_smoothness(_flat(flows))
    assert torch.allclose(terms["image"], image) and torch.allclose(terms["flow"], flow)
    assert torch.allclose(terms["loss"], image + 0.5 * flow)


def test_perfect_predictions_leave_only_the_smoothness_of_the_flow():
    target, target_flows = _batch(2)
    terms = SynthesisLoss()(target, target_flows, target, target, target_flows)
    assert float(terms["image"]) == pytest.approx(0.0, abs=1e-5) and float(terms["mse_flow"]) == 0.0
    assert float(terms["flow"]) == pytest.approx(0.1 * float(second_order_smoothness(target_flows.flatten(0, 1))))


def test_alpha_one_ignores_the_flow_branch_image():
    target, target_flows = _batch(3)
    loss = SynthesisLoss(alpha=1.0)
    a = loss(target, target_flows, target, torch.zeros_like(target), target_flows)
    b = loss(target, target_flows, target, torch.ones_like(target), target_flows)
    assert torch.equal(a["image"], b["image"])


def test_bad_weights_and_shapes_are_one_line_errors():
    with pytest.raises(ValueError, match="alpha"):
        SynthesisLoss(alpha=1.5)
    with pytest.raises(ValueError, match="flow_weight"):
        SynthesisLoss(flow_weight=-1)
    target, flows = _batch(4)
    with pytest.raises(ValueError, match="flows: expected"):
        SynthesisLoss()(target, flows, target, target, flows[:, :, :1])
