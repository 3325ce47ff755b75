"""Phy-UGen: step and rollout shapes, the action plane, the observed-frame mask, the warped estimate, training."""

import pytest
import torch
import torch.nn.functional as F

from usflow.flow import warp
from usflow.models.phydnet import moment_loss
from usflow.models.phyugen import PhyUGen

DEFAULT_PARAMETERS = 531_497
SIZE = 32


def _blob_sequences(length: int = 4, size: int = SIZE) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Two sequences of a Gaussian blob pushed down by a force ``F_t = 2 + 2t`` N, by 1.5 and 0.75 px per
    newton above 2 N: (images ``(2, T, 1, H, W)``, flows ``(2, T, 2, H, W)`` from frame 0, forces ``(2, T)``)."""
    forces = (2.0 + 2.0 * torch.arange(length, dtype=torch.float32)).expand(2, length)
    stiffness = torch.tensor([1.5, 0.75])[:, None]
    shift = stiffness * (forces - forces[:, :1])  # (2, T) px down
    ys, xs = torch.meshgrid(torch.arange(size, dtype=torch.float32), torch.arange(size, dtype=torch.float32),
                            indexing="ij")
    centre_x = torch.tensor([12.0, 20.0])[:, None, None, None]
    centre_y = 10.0 + shift[:, :, None, None]
    images = torch.exp(-((xs - centre_x) ** 2 + (ys - centre_y) ** 2) / (2 * 3.0**2))[:, :, None]
    flows = torch.zeros(2, length, 2, size, size)
    flows[:, :, 1] = -shift[:, :, None, None]  # I_t(x) = I_1(x − shift): u = (0, −shift)
    return images, flows, forces


def _net() -> PhyUGen:
    torch.manual_seed(0)
    return PhyUGen()


def test_a_step_predicts_an_image_and_a_flow():
    net = _net()
    image, flow = torch.rand(2, 1, SIZE, SIZE), torch.randn(2, 2, SIZE, SIZE)
    first = net.step(image, flow, torch.tensor([2.0, 1.0]))
    assert first.image.shape == (2, 1, SIZE, SIZE) and first.flow.shape == (2, 2, SIZE, SIZE)
    assert 0 <= first.image.min() and first.image.max() <= 1
    assert first.state.image.physical.shape == first.state.flow.physical.shape == (2, 32, SIZE // 4, SIZE // 4)
    second = net.step(first.image, first.flow, torch.tensor([2.0, 1.0]), first.state)
    assert not torch.allclose(second.image, net.step(first.image, first.flow, torch.tensor([2.0, 1.0])).image)


def test_the_force_step_changes_both_predictions():
    net = _net()
    image, flow = torch.rand(2, 1, SIZE, SIZE), torch.randn(2, 2, SIZE, SIZE)
    state = net.step(image, flow, torch.zeros(2)).state
    small = net.step(image, flow, torch.full((2,), 1.0), state)
    large = net.step(image, flow, torch.full((2,), 4.0), state)
    assert (small.image - large.image).abs().max() > 1e-4
    assert (small.flow - large.flow).abs().max() > 1e-4


def test_at_initialisation_the_image_is_the_image_branch_alone():
    """The aggregator starts at zero and the fusion at PhyDNet's sum: the image branch's own prediction."""
    net = _net()
    image, flow, force_step = torch.rand(2, 1, SIZE, SIZE), torch.randn(2, 2, SIZE, SIZE), torch.tensor([1.0, -2.0])
    step = net.step(image, flow, force_step)
    plane = (force_step / net.action_scale_n)[:, None, None, None].expand(2, 1, SIZE, SIZE)
    alone, _ = net.image_branch(torch.cat([image, plane], dim=1))
    torch.testing.assert_close(step.image, torch.sigmoid(alone))
    flow_alone, _ = net.flow_branch(torch.cat([flow / net.flow_scale_px, plane], dim=1))
    torch.testing.assert_close(step.flow, flow_alone * net.flow_scale_px)
    torch.testing.assert_close(net.step(image, flow * 3, force_step).image, step.image)


def test_with_flow_increment_the_flow_branch_decodes_the_change_of_the_flow():
    torch.manual_seed(0)
    net = PhyUGen(flow_increment=True)
    image, flow, force_step = torch.rand(2, 1, SIZE, SIZE), torch.randn(2, 2, SIZE, SIZE), torch.tensor([1.0, -2.0])
    plane = (force_step / net.action_scale_n)[:, None, None, None].expand(2, 1, SIZE, SIZE)
    change, _ = net.flow_branch(torch.cat([flow / net.flow_scale_px, plane], dim=1))
    torch.testing.assert_close(net.step(image, flow, force_step).flow, flow + change * net.flow_scale_px)
    last = net.flow_branch.decoder.blocks[-1]  # a branch that decodes no change keeps the current flow
    torch.nn.init.zeros_(last.weight)
    torch.nn.init.zeros_(last.bias)
    torch.testing.assert_close(net.step(image, flow, force_step).flow, flow)
    assert PhyUGen(**net.config).flow_increment
    with pytest.raises(ValueError, match="flow_increment: expected true or false"):
        PhyUGen(flow_increment="yes")


def test_step_validates_its_inputs():
    net = _net()
    image, flow = torch.rand(2, 1, SIZE, SIZE), torch.randn(2, 2, SIZE, SIZE)
    with pytest.raises(ValueError, match=r"flow: expected \(B, 2, H, W\)"):
        net.step(image, flow[:1], torch.zeros(2))
    with pytest.raises(ValueError, match=r"force_step: expected \(B,\) = \(2,\)"):
        net.step(image, flow, torch.zeros(2, 1))
    with pytest.raises(ValueError, match="image: expected H and W divisible by 4"):
        net.step(image[..., :30], flow[..., :30], torch.zeros(2))
    with pytest.raises(ValueError, match="flow_scale_px: expected a positive finite number"):
        PhyUGen(flow_scale_px=0)


def test_rollout_shapes_and_the_warped_estimate():
    net = _net()
    images, flows, forces = _blob_sequences(length=4)
    out = net.rollout(images, flows, forces, torch.tensor([True, False, True, False]))
    assert out.images.shape == out.warped.shape == (2, 3, 1, SIZE, SIZE) and out.flows.shape == (2, 3, 2, SIZE, SIZE)
    for t in range(3):
        torch.testing.assert_close(out.warped[:, t], warp(images[:, 0], out.flows[:, t]))


def test_rollout_needs_the_first_frame_observed():
    net = _net()
    images, flows, forces = _blob_sequences(length=4)
    with pytest.raises(ValueError, match="observed: expected frame 0 to be observed"):
        net.rollout(images, flows, forces, torch.tensor([False, True, True, True]))
    with pytest.raises(ValueError, match="observed: expected frame 0 to be observed"):
        net.rollout(images, flows, forces, torch.tensor([[True] * 4, [False] * 4]))
    with pytest.raises(ValueError, match=r"observed: expected a bool tensor \(4,\) or \(2, 4\)"):
        net.rollout(images, flows, forces, torch.ones(4))
    with pytest.raises(ValueError, match=r"forces: expected \(B, T\) = \(2, 4\)"):
        net.rollout(images, flows, forces[:, :3], torch.ones(4, dtype=torch.bool))


def _changed_frame_2(net: PhyUGen, observed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per sample and predicted frame 1 … 4 of a 5-frame rollout: did changing the true frame 2 change the
    predicted (image, flow)? Bool ``(2, 4)`` each."""
    images, flows, forces = _blob_sequences(length=5)
    changed = images.clone()
    changed[:, 2] = torch.rand_like(changed[:, 2])
    with torch.no_grad():
        a, b = net.rollout(images, flows, forces, observed), net.rollout(changed, flows, forces, observed)
    return (a.images != b.images).flatten(2).any(-1), (a.flows != b.flows).flatten(2).any(-1)


def test_observed_frames_are_read_and_the_others_predicted():
    net = _net()
    image_changed, flow_changed = _changed_frame_2(net, torch.ones(5, dtype=torch.bool))  # teacher forcing
    assert image_changed.tolist() == [[False, False, True, True]] * 2  # frame 2 is the input predicting 3, 4
    assert not flow_changed.any()  # the flow branch reads flows only
    image_changed, _ = _changed_frame_2(net, torch.tensor([True, False, False, False, False]))
    assert not image_changed.any()
    observed = torch.tensor([[True] * 5, [True] + [False] * 4])  # per sequence
    image_changed, _ = _changed_frame_2(net, observed)
    assert image_changed.tolist() == [[False, False, True, True], [False] * 4]


def test_config_rebuilds_the_network():
    net = PhyUGen(nf=8, lstm_hidden=[8, 16], action_scale_n=4, flow_scale_px=2.0)
    rebuilt = PhyUGen(**net.config)
    expected = {"nf": 8, "kernel_size": 7, "lstm_hidden": [8, 16], "action_scale_n": 4.0, "flow_scale_px": 2.0,
                "flow_increment": False}
    assert net.config == expected
    rebuilt.load_state_dict(net.state_dict())


def test_physics_cells_and_the_documented_parameter_count():
    net = _net()
    cells = net.physics_cells()
    assert cells == [net.image_branch.phycell, net.flow_branch.phycell]
    assert sum(p.numel() for p in net.parameters()) == DEFAULT_PARAMETERS
    assert f"{DEFAULT_PARAMETERS:,}" in PhyUGen.__doc__


def test_training_on_a_force_sequence_reduces_the_loss():
    """40 Adam steps, teacher forcing, image MSE plus the moment loss of both PhyCells: both parts fall."""
    net = _net()
    images, flows, forces = _blob_sequences(length=4)
    observed = torch.ones(4, dtype=torch.bool)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    image_errors, losses = [], []
    for _ in range(40):
        out = net.rollout(images, flows, forces, observed)
        image_error = F.mse_loss(out.images, images[:, 1:])
        loss = image_error + sum(moment_loss(cell) for cell in net.physics_cells())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        image_errors.append(image_error.item())
        losses.append(loss.item())
    assert losses[-1] < 0.7 * losses[0]
    assert image_errors[-1] < 0.5 * image_errors[0]
