"""The FlowNetS registrar: padding of odd sizes, multi-scale outputs, training, the warm start, weights files."""

import pytest
import torch

from usflow.flow import compose, warp
from usflow.losses.registration import sequence_flow_error
from usflow.models.flownet import FlowNetRegistrar, _padding
from usflow.pipeline import Pipeline
from usflow.registration import build_registrar, load_registrar, registrar_record

from ..conftest import save_registrar

DEFAULT_PARAMETERS = 2_433_274


def _texture(size: int = 64, batch: int = 1, seed: int = 0) -> torch.Tensor:
    """A smooth random image ``(batch, 1, size, size)`` in [0, 1]."""
    torch.manual_seed(seed)
    return torch.nn.functional.avg_pool2d(torch.rand(batch, 1, size, size), 5, 1, 2)


def _shift(reference: torch.Tensor, dx: float, dy: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``reference`` moved by the constant flow (dx, dy): ``(deformed, flow)``."""
    flow = torch.zeros(reference.shape[0], 2, *reference.shape[-2:])
    flow[:, 0], flow[:, 1] = dx, dy
    return warp(reference, flow), flow


def test_odd_sizes_are_padded_to_multiples_of_64_and_cropped_back():
    left, right, top, bottom = _padding(70, 90)
    assert (70 + top + bottom, 90 + left + right) == (128, 128) and _padding(64, 128) == (0, 0, 0, 0)
    net = FlowNetRegistrar().eval()
    with torch.no_grad():
        flow = net(torch.rand(2, 1, 70, 90), torch.rand(2, 1, 70, 90))
    assert flow.shape == (2, 2, 70, 90) and flow.dtype == torch.float32 and torch.isfinite(flow).all()


def test_iterations_run_coarsest_to_finest_and_forward_is_the_finest():
    net = FlowNetRegistrar().eval()
    deformed, reference = torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64)
    with torch.no_grad():
        scales = net.flownet(torch.rand(1, 2, 64, 64))
        flows = net.iterations(deformed, reference)
        final = net(deformed, reference)
    assert [tuple(s.shape[-2:]) for s in scales] == [(1, 1), (2, 2), (4, 4), (8, 8), (16, 16)]
    assert len(flows) == 5 and all(f.shape == (1, 2, 64, 64) for f in flows)
    torch.testing.assert_close(flows[-1], final)


def test_default_parameter_count_is_the_documented_one():
    net = FlowNetRegistrar()
    assert sum(p.numel() for p in net.parameters()) == DEFAULT_PARAMETERS
    assert f"{DEFAULT_PARAMETERS:,}" in FlowNetRegistrar.__doc__
    assert sum(p.numel() for p in FlowNetRegistrar(width=0.5).parameters()) > 3 * DEFAULT_PARAMETERS


def test_training_on_a_known_shift_reduces_the_multiscale_error():
    """20 Adam steps on the (+2, −1) px shift of a smooth texture, every scale scored (FlowNet's multi-scale loss)."""
    reference = _texture(batch=2)
    deformed, flow = _shift(reference, 2.0, -1.0)
    torch.manual_seed(0)
    net = FlowNetRegistrar()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(20):
        loss = sequence_flow_error(net.iterations(deformed, reference), flow, None, gamma=0.8)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[0] == pytest.approx(3.0, abs=0.05)  # |2| + |−1|: an untrained net predicts ~0
    assert losses[-1] < 0.3 * losses[0]


def test_an_untrained_net_gives_near_zero_flow_on_identical_inputs():
    image = _texture()
    net = FlowNetRegistrar().eval()
    with torch.no_grad():
        flows = net.iterations(image, image.clone())
    assert max(float(f.abs().max()) for f in flows) < 0.05


def test_warm_start_composes_the_init_with_the_residual():
    reference = _texture()
    deformed, shift = _shift(reference, 3.0, -2.0)
    net = FlowNetRegistrar().eval()
    with torch.no_grad():
        torch.testing.assert_close(net(deformed, reference, flow_init=torch.zeros_like(shift)), net(deformed, reference))
        residual = net(deformed, warp(reference, shift))
        torch.testing.assert_close(net(deformed, reference, flow_init=shift), shift + residual)  # constant: u = init + r
        smooth = shift * torch.linspace(0, 1, 64).view(1, 1, 1, 64)
        residual = net(deformed, warp(reference, smooth))
        torch.testing.assert_close(net(deformed, reference, flow_init=smooth), compose(smooth, residual))


def test_the_record_rebuilds_the_same_registrar(tmp_path):
    torch.manual_seed(3)
    net = FlowNetRegistrar(width=0.125)
    rebuilt = build_registrar(registrar_record(net))
    assert type(rebuilt) is FlowNetRegistrar and rebuilt.config == net.config == {"width": 0.125}
    loaded = load_registrar(save_registrar(net, tmp_path / "flownet.pt"))
    pair = torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64)
    with torch.no_grad():
        torch.testing.assert_close(loaded(*pair), net.eval()(*pair))


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda net: net(torch.rand(1, 3, 64, 64), torch.rand(1, 3, 64, 64)), r"\(B, 1, H, W\)"),
        (lambda net: net(torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 32)), r"\(B, 1, H, W\)"),
        (lambda net: net(torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64), flow_init=torch.zeros(1, 2, 32, 32)), "flow_init"),
        (lambda net: FlowNetRegistrar(width=0), "width"),
        (lambda net: FlowNetRegistrar(width=-0.5), "width"),
        (lambda net: FlowNetRegistrar(width=float("nan")), "width"),
        (lambda net: FlowNetRegistrar(width="wide"), "width"),
    ],
)
def test_bad_inputs_raise_one_line_naming_the_argument(call, argument):
    with pytest.raises(ValueError, match=argument) as error:
        call(FlowNetRegistrar())
    assert "\n" not in str(error.value)


def test_weights_from_a_usflow_file_or_a_pipelines_last_flownet(tmp_path):
    torch.manual_seed(4)
    trained = FlowNetRegistrar()
    loaded = FlowNetRegistrar(pretrained=save_registrar(trained, tmp_path / "flownet.pt"))
    assert all(torch.equal(a, b) for a, b in zip(trained.state_dict().values(), loaded.state_dict().values()))
    first, last = FlowNetRegistrar(), FlowNetRegistrar()
    from_chain = FlowNetRegistrar(pretrained=save_registrar(Pipeline(stages=[first, last]), tmp_path / "chain.pt"))
    assert all(torch.equal(a, b) for a, b in zip(last.state_dict().values(), from_chain.state_dict().values()))
    assert "pretrained" not in loaded.config


def test_bad_weights_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="model.net.pretrained=.*no such file"):
        FlowNetRegistrar(pretrained=str(tmp_path / "missing.pt"))
    other_width = save_registrar(FlowNetRegistrar(width=0.125), tmp_path / "narrow.pt")
    with pytest.raises(ValueError, match="does not match a FlowNet of width 0.25"):
        FlowNetRegistrar(pretrained=other_width)
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {"net.raft.conv.weight": torch.zeros(1)}}, foreign)
    with pytest.raises(ValueError, match="model.net.pretrained=.*no 'net.flownet.' weights"):
        FlowNetRegistrar(pretrained=str(foreign))
