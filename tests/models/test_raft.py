"""The RAFT wrapper: padding of odd sizes, the warm start, weights from a local file only."""

import pytest
import torch

from usflow.flow import warp
from usflow.data.resample import resample_flows
from usflow.models.raft import RAFTRegistrar, _padding

from usflow.registration import load_registrar

from ..conftest import save_registrar


def test_padding_rules():
    assert _padding(128, 128, 128) == (0, 0, 0, 0)
    left, right, top, bottom = _padding(61, 130, 128)
    assert (61 + top + bottom) == 128 and (130 + left + right) == 136


def test_odd_sizes_are_padded_and_cropped_back():
    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=2).eval()
    with torch.no_grad():
        flows = net.iterations(torch.rand(1, 1, 61, 75), torch.rand(1, 1, 61, 75))
    assert len(flows) == 2 and flows[-1].shape == (1, 2, 61, 75) and torch.isfinite(flows[-1]).all()


def test_fewer_iterations_share_the_weights_and_stop_early():
    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=4).eval()
    two = net.with_iterations(2)
    assert two.raft is net.raft and net.num_iters == 4 and two.config == {**net.config, "num_iters": 2}
    pair = torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64)
    with torch.no_grad():
        torch.testing.assert_close(two(*pair), net.iterations(*pair)[1])
    with pytest.raises(ValueError, match="num_iters"):
        net.with_iterations(0)


def _shifted_pair():
    """A smooth random 128 px image and its copy shifted by (4, −3) px: ``(reference, deformed, flow)``."""
    torch.manual_seed(0)
    ref = torch.nn.functional.avg_pool2d(torch.rand(1, 1, 128, 128), 5, 1, 2)
    gt = torch.zeros(1, 2, 128, 128)
    gt[:, 0], gt[:, 1] = 4.0, -3.0
    return ref, warp(ref, gt), gt


@pytest.mark.parametrize("input_scale", [1.0, 1.5])
def test_warm_start_from_ground_truth_beats_zero_start(input_scale):
    ref, deformed, gt = _shifted_pair()
    net = RAFTRegistrar(num_iters=1, input_scale=input_scale).eval()  # untrained: one update barely moves the flow
    with torch.no_grad():
        from_zero = net(deformed, ref)
        from_gt = net(deformed, ref, flow_init=gt)
    err = lambda f: float((f - gt).norm(dim=1).mean())  # noqa: E731
    assert err(from_gt) < 0.5 * err(from_zero)


def test_bad_inputs_and_weights(tmp_path):
    net = RAFTRegistrar(num_iters=1)
    with pytest.raises(ValueError, match=r"\(B, 1, H, W\)"):
        net(torch.rand(1, 3, 64, 64), torch.rand(1, 3, 64, 64))
    with pytest.raises(ValueError, match="flow_init"):
        net(torch.rand(1, 1, 64, 64), torch.rand(1, 1, 64, 64), flow_init=torch.zeros(1, 2, 32, 32))
    with pytest.raises(ValueError, match="variant"):
        RAFTRegistrar(variant="raft_huge")
    with pytest.raises(FileNotFoundError, match="model.net.pretrained=.*no such file"):
        RAFTRegistrar(pretrained=str(tmp_path / "missing.pth"))
    wrong = tmp_path / "wrong.pth"
    torch.save({"conv.weight": torch.zeros(1)}, wrong)
    with pytest.raises(ValueError, match="does not match raft_small"):
        RAFTRegistrar(pretrained=str(wrong))
    good = tmp_path / "small.pth"
    torch.save(RAFTRegistrar().raft.state_dict(), good)
    assert RAFTRegistrar(pretrained=str(good)).variant == "raft_small"


def test_weights_from_a_usflow_checkpoint(tmp_path):
    """model.net.pretrained also takes a training checkpoint (synthetic-warp pre-training → fine-tuning)."""
    torch.manual_seed(1)
    trained = RAFTRegistrar()
    ckpt = tmp_path / "last.ckpt"
    torch.save({"state_dict": {f"net.raft.{k}": v for k, v in trained.raft.state_dict().items()}}, ckpt)
    loaded = RAFTRegistrar(pretrained=str(ckpt))
    for (name, a), b in zip(trained.raft.state_dict().items(), loaded.raft.state_dict().values()):
        assert torch.equal(a, b), name


def test_weights_from_a_pipeline_take_its_last_network(tmp_path):
    """model.net.pretrained=<a pipeline's checkpoint> starts from that pipeline's last RAFT stage."""
    from usflow.baselines import FlowSmoothing
    from usflow.pipeline import Pipeline

    torch.manual_seed(5)
    first, last = RAFTRegistrar(num_iters=1), RAFTRegistrar(num_iters=1)
    chain = save_registrar(Pipeline(stages=[first, FlowSmoothing(sigma=2.0), last]), tmp_path / "chain.pt")
    loaded = RAFTRegistrar(pretrained=chain)
    for (name, a), b in zip(last.raft.state_dict().items(), loaded.raft.state_dict().values()):
        assert torch.equal(a, b), name
    assert not all(torch.equal(a, b) for a, b in zip(first.raft.state_dict().values(), loaded.raft.state_dict().values()))


def test_network_is_one_raft_pass_and_records_only_its_own_options():
    net = RAFTRegistrar(num_iters=3)
    assert net.config == {"variant": "raft_small", "num_iters": 3, "min_size": 128}
    assert [type(m).__name__ for m in net.children()] == ["RAFT"]
    with pytest.raises(TypeError, match="guide"):
        RAFTRegistrar(guide="x.pt")  # combinations are pipelines (usflow.pipeline), not network options


def test_a_resampled_input_gives_the_flow_in_the_frames_pixels_and_is_recorded(tmp_path):
    net = RAFTRegistrar(num_iters=2).eval()
    scaled = net.with_input_scale(1.5)
    assert scaled.raft is net.raft and net.input_scale == 1.0 and "input_scale" not in net.config
    assert scaled.config == {**net.config, "input_scale": 1.5}
    assert load_registrar(save_registrar(scaled, tmp_path / "scaled.pt")).input_scale == 1.5
    ref, deformed, gt = _shifted_pair()
    with torch.no_grad():
        flow = scaled(deformed[..., :100, :90], ref[..., :100, :90], flow_init=gt[..., :100, :90])
        assert flow.shape == (1, 2, 100, 90) and torch.isfinite(flow).all()
        # the frames' own encoding is the one a joint pass computes, at the resampled size
        features = scaled.encode(deformed), scaled.encode(ref)
        assert features[0].shape[-2:] == (24, 24)  # 128 px × 1.5 = 192 px, at 1/8
        torch.testing.assert_close(scaled.iterations(deformed, ref, deformed_features=features[0],
                                                     reference_features=features[1])[-1], scaled(deformed, ref))
    with pytest.raises(ValueError, match=r"input_scale: expected a positive factor, got 0"):
        RAFTRegistrar(input_scale=0)


def test_a_warm_start_is_resampled_into_the_networks_pixels_and_back():
    constant = torch.tensor([2.0, -1.0]).view(1, 2, 1, 1).expand(1, 2, 40, 60)
    grown = resample_flows(constant, (80, 90))  # 2× axially, 1.5× laterally
    torch.testing.assert_close(grown[:, 0], torch.full((1, 80, 90), 3.0))
    torch.testing.assert_close(grown[:, 1], torch.full((1, 80, 90), -2.0))
    torch.testing.assert_close(resample_flows(grown, (40, 60)), constant)
