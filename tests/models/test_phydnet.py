"""PhyDNet: moment matrices of known finite differences, the moment loss, the cells, the state passing."""

import math

import pytest
import torch
import torch.nn.functional as F

from usflow.models.phydnet import (
    ConvLSTM,
    ConvLSTMCell,
    FrameDecoder,
    FrameEncoder,
    LatentDecoder,
    LatentEncoder,
    PhyCell,
    PhyDNet,
    PhyDNetState,
    moment_loss,
    moment_matrix,
    moment_targets,
)


def _centred(kernel: list[list[float]], size: int) -> torch.Tensor:
    """A small float64 kernel zero-padded to ``(size, size)``, centre on centre."""
    small = torch.tensor(kernel, dtype=torch.float64)
    pad = (size - small.shape[-1]) // 2
    return F.pad(small, (pad, pad, pad, pad))


DELTA = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
CENTRAL_DX = [[0.0, 0.0, 0.0], [-0.5, 0.0, 0.5], [0.0, 0.0, 0.0]]
LAPLACIAN = [[0.0, 1.0, 0.0], [1.0, -4.0, 1.0], [0.0, 1.0, 0.0]]


def _inverse_moments(size: int) -> torch.Tensor:
    """``(size², size, size)`` float64 filters whose moments are exactly :func:`moment_targets`."""
    offsets = torch.arange(size, dtype=torch.float64) - (size - 1) // 2
    basis = torch.stack([offsets**i / math.factorial(i) for i in range(size)])
    inverse = torch.linalg.inv(basis)
    return inverse @ moment_targets(size).double() @ inverse.T


@pytest.mark.parametrize("size", [3, 7])
def test_the_delta_kernel_has_only_the_zeroth_moment(size):
    m = moment_matrix(_centred(DELTA, size))
    expected = torch.zeros(size, size, dtype=torch.float64)
    expected[0, 0] = 1.0
    torch.testing.assert_close(m, expected)


@pytest.mark.parametrize("size", [3, 7])
def test_the_central_x_difference_has_the_first_x_moment(size):
    m = moment_matrix(_centred(CENTRAL_DX, size))
    assert m[0, 1].item() == pytest.approx(1.0)
    assert [m[0, 0].item(), m[1, 0].item(), m[0, 2].item(), m[1, 1].item()] == pytest.approx([0.0] * 4, abs=1e-12)
    if size > 3:
        assert m[0, 3].item() == pytest.approx(1 / 6)  # its truncation error: (h²/6) ∂³_x


@pytest.mark.parametrize("size", [3, 7])
def test_the_five_point_laplacian_has_both_second_moments(size):
    m = moment_matrix(_centred(LAPLACIAN, size))
    assert [m[2, 0].item(), m[0, 2].item()] == pytest.approx([1.0, 1.0])
    assert [m[0, 0].item(), m[1, 0].item(), m[0, 1].item(), m[1, 1].item()] == pytest.approx([0.0] * 4, abs=1e-12)


def _apply_at(kernel: torch.Tensor, y: int, x: int) -> float:
    """``F.conv2d`` of ``kernel`` over ``f = x² y`` (x the column, y the row), read at pixel ``(y, x)``."""
    ys, xs = torch.meshgrid(torch.arange(16.0), torch.arange(16.0), indexing="ij")
    image = (xs**2 * ys).double()[None, None]
    out = F.conv2d(image, kernel[None, None], padding=kernel.shape[-1] // 2)
    return out[0, 0, y, x].item()


def test_a_convolution_applies_the_derivatives_its_moments_say():
    """For ``f = x² y``: ``Σ m[i, j] ∂^i_y ∂^j_x f`` exactly (degree 3 < k), row index ↔ y, column ↔ x."""
    y, x = 7, 6
    assert _apply_at(_centred(LAPLACIAN, 7), y, x) == pytest.approx(2 * y)  # ∇²(x² y) = 2y
    torch.manual_seed(0)
    for size in (3, 5):
        kernel = torch.randn(size, size, dtype=torch.float64)
        m = moment_matrix(kernel)
        derivatives = {(0, 0): x * x * y, (0, 1): 2 * x * y, (1, 0): x * x, (0, 2): 2 * y, (1, 1): 2 * x, (1, 2): 2}
        expected = sum(m[i, j].item() * d for (i, j), d in derivatives.items())
        assert _apply_at(kernel, y, x) == pytest.approx(expected)


def test_moment_matrix_keeps_batch_shape_and_dtype_and_rejects_bad_kernels():
    kernels = torch.randn(4, 3, 7, 7)
    m = moment_matrix(kernels)
    assert m.shape == (4, 3, 7, 7) and m.dtype == torch.float32
    torch.testing.assert_close(m[2, 1], moment_matrix(kernels[2, 1]))
    with pytest.raises(ValueError, match="kernels: expected square filters of odd size"):
        moment_matrix(torch.randn(2, 4, 4))
    with pytest.raises(ValueError, match="kernels: expected square filters of odd size"):
        moment_matrix(torch.randn(5, 3))


def test_moment_targets_are_one_hot_in_filter_order():
    targets = moment_targets(7)
    assert targets.shape == (49, 7, 7)
    assert (targets.sum(dim=(1, 2)) == 1).all()
    assert all(targets[i * 7 + j, i, j] == 1 for i in range(7) for j in range(7))


def test_the_moment_loss_is_zero_at_exact_derivative_filters_and_averages_over_channels():
    cell = PhyCell(input_dim=3, kernel_size=3)
    with torch.no_grad():
        cell.derivatives.weight.copy_(_inverse_moments(3)[:, None].expand(9, 3, 3, 3))
    assert moment_loss(cell).item() == pytest.approx(0.0, abs=1e-10)
    one, three = PhyCell(input_dim=1), PhyCell(input_dim=3)
    with torch.no_grad():
        three.derivatives.weight.copy_(one.derivatives.weight.expand(49, 3, 7, 7))
    assert moment_loss(three).item() == pytest.approx(moment_loss(one).item(), rel=1e-6)


def _train_moments(cell: PhyCell, steps: int) -> None:
    optimizer = torch.optim.Adam(cell.parameters(), lr=0.1)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, steps)
    for _ in range(steps):
        loss = moment_loss(cell)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()


def _moment_error(cell: PhyCell) -> float:
    weight = cell.derivatives.weight.detach()
    return (moment_matrix(weight.transpose(0, 1)) - moment_targets(weight.shape[-1])).abs().max().item()


def test_training_on_the_moment_loss_alone_makes_the_filters_derivatives():
    torch.manual_seed(0)
    cell = PhyCell(input_dim=2, kernel_size=3)
    assert _moment_error(cell) > 0.5
    _train_moments(cell, 800)
    assert _moment_error(cell) < 1e-2
    # 7 x 7 (PhyDNet's size): the highest orders need huge weights, so only the loss is checked
    cell = PhyCell(input_dim=2, kernel_size=7)
    initial = moment_loss(cell).item()
    _train_moments(cell, 300)
    assert moment_loss(cell).item() < initial / 100


def test_a_phycell_trained_to_predict_diffusion_keeps_its_constrained_moments():
    """Prediction loss plus the moment loss: the cell learns a diffusion step h' = h + 0.1·Δh (its 3 x 3 filters,
    all 9 moments constrained, span the Laplacian) while its filters stay derivatives within 0.05."""
    torch.manual_seed(0)
    cell = PhyCell(input_dim=2, kernel_size=3)
    laplacian = torch.tensor(LAPLACIAN).expand(2, 1, 3, 3)
    optimizer = torch.optim.Adam(cell.parameters(), lr=0.1)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, 600)
    errors = []
    for _ in range(600):
        hidden = F.avg_pool2d(torch.randn(8, 2, 20, 20), 3, stride=1)  # (8, 2, 18, 18), smooth
        target = hidden + 0.1 * F.conv2d(hidden, laplacian, padding=1, groups=2)
        error = F.mse_loss(cell(hidden, hidden), target)  # the observation is the state itself: no correction
        loss = error + 30.0 * moment_loss(cell)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
        errors.append(error.item())
    assert sum(errors[-20:]) < 0.2 * sum(errors[:20])
    assert _moment_error(cell) < 0.05


def test_phycell_predicts_with_its_filters_and_corrects_towards_the_observation():
    torch.manual_seed(0)
    cell = PhyCell(input_dim=4)
    x, hidden = torch.randn(2, 4, 8, 8), torch.randn(2, 4, 8, 8)
    assert cell(x, hidden).shape == (2, 4, 8, 8)
    with torch.no_grad():
        cell.gate.weight.zero_()
        cell.gate.bias.fill_(30.0)  # gain 1: the observation
        torch.testing.assert_close(cell(x, hidden), x)
        cell.gate.bias.fill_(-30.0)  # gain 0: the prediction alone
        prediction = hidden + cell.combine(cell.norm(cell.derivatives(hidden)))
        torch.testing.assert_close(cell(x, hidden), prediction)
    assert cell.norm.num_groups == 7 and cell.derivatives.out_channels == 49
    with pytest.raises(ValueError, match="PhyCell: expected x and hidden"):
        cell(x, hidden[:, :3])
    with pytest.raises(ValueError, match="kernel_size: expected a positive odd integer"):
        PhyCell(input_dim=4, kernel_size=4)


def test_convlstm_cell_gates_are_ordered_i_f_o_g():
    cell = ConvLSTMCell(input_dim=2, hidden_dim=3)
    x = torch.randn(1, 2, 5, 5)
    h, c = torch.randn(1, 3, 5, 5), torch.randn(1, 3, 5, 5)
    with torch.no_grad():
        cell.conv.weight.zero_()
        big, g = 30.0, math.atanh(0.5)
        cell.conv.bias.copy_(torch.tensor([big] * 3 + [-big] * 3 + [big] * 3 + [g] * 3))  # i = 1, f = 0, o = 1
        new_h, new_c = cell(x, (h, c))
        torch.testing.assert_close(new_c, torch.full_like(c, 0.5))
        torch.testing.assert_close(new_h, torch.tanh(new_c))
        cell.conv.bias.copy_(torch.tensor([-big] * 3 + [big] * 3 + [-big] * 3 + [g] * 3))  # i = 0, f = 1, o = 0
        new_h, new_c = cell(x, (h, c))
        torch.testing.assert_close(new_c, c)
        torch.testing.assert_close(new_h, torch.zeros_like(h))


def test_convlstm_starts_at_zeros_and_carries_its_state():
    torch.manual_seed(0)
    lstm = ConvLSTM(input_dim=4, hidden_dims=(8, 6))
    x = torch.randn(2, 4, 8, 8)
    top, state = lstm(x)
    assert top.shape == (2, 6, 8, 8) and [s[0].shape[1] for s in state] == [8, 6]
    zeros = [(torch.zeros(2, 8, 8, 8),) * 2, (torch.zeros(2, 6, 8, 8),) * 2]
    torch.testing.assert_close(lstm(x, zeros)[0], top)
    assert not torch.allclose(lstm(x, state)[0], top)
    with pytest.raises(ValueError, match=r"state: expected one \(h, c\) per layer \(2\), got 1"):
        lstm(x, state[:1])


def test_encoders_and_decoders_change_resolution_by_four():
    x = torch.randn(2, 3, 32, 48)
    latent = FrameEncoder(in_channels=3, nf=16)(x)
    assert latent.shape == (2, 32, 8, 12)
    assert LatentEncoder(channels=32)(latent).shape == LatentDecoder(channels=32)(latent).shape == latent.shape
    assert FrameDecoder(out_channels=2, nf=16)(latent).shape == (2, 2, 32, 48)
    assert FrameEncoder(in_channels=1, nf=24)(torch.randn(1, 1, 8, 8)).shape == (1, 48, 2, 2)  # gcd(16, ·) groups
    with pytest.raises(ValueError, match=r"x: expected \(B, 3, H, W\) with H and W divisible by 4"):
        FrameEncoder(in_channels=3, nf=16)(torch.randn(2, 3, 30, 48))


def test_phydnet_steps_from_a_zero_state_and_carries_it():
    torch.manual_seed(0)
    net = PhyDNet(in_channels=2, out_channels=3)
    x = torch.rand(2, 2, 32, 32)
    physical, residual, state = net.encode(x)
    assert physical.shape == residual.shape == (2, 32, 8, 8)
    torch.testing.assert_close(state.physical, physical)
    torch.testing.assert_close(state.residual[-1][0], residual)
    output, _ = net(x)
    assert output.shape == (2, 3, 32, 32)
    torch.testing.assert_close(net.decode(physical, residual), output)
    zeros = torch.zeros(2, 32, 8, 8)
    torch.testing.assert_close(net(x, PhyDNetState(physical=zeros, residual=[(zeros, zeros)]))[0], output)
    torch.testing.assert_close(net(x, PhyDNetState())[0], output)
    carried, _ = net(x, state)
    assert not torch.allclose(carried, output)
    assert net.physics_cells() == [net.phycell]


def test_phydnet_weights_are_lecun_normal_with_zero_biases():
    torch.manual_seed(0)
    net = PhyDNet(in_channels=1, out_channels=1, nf=32, lstm_hidden=(64,))
    weight = net.phycell.derivatives.weight  # fan_in 64 · 49
    assert weight.std().item() == pytest.approx(1 / math.sqrt(64 * 49), rel=0.05)
    assert all((m.bias == 0).all() for m in net.modules() if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d)))


def test_phydnet_validates_its_widths():
    with pytest.raises(ValueError, match=r"lstm_hidden: expected the last width to equal 2·nf = 32, got \(64,\)"):
        PhyDNet(in_channels=1, out_channels=1, nf=16, lstm_hidden=(64,))
    with pytest.raises(ValueError, match="nf: expected a positive integer"):
        PhyDNet(in_channels=1, out_channels=1, nf=0)
    with pytest.raises(ValueError, match="lstm_hidden: expected a non-empty sequence"):
        PhyDNet(in_channels=1, out_channels=1, lstm_hidden=())
