"""The RAFT wrapper: padding of odd sizes, the warm start, weights from a local file only."""

import pytest
import torch

from usflow.flow import warp
from usflow.models.raft import RAFTRegistrar, _padding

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


def _shifted_pair():
    """A smooth random 128 px image and its copy shifted by (4, −3) px: ``(reference, deformed, flow)``."""
    torch.manual_seed(0)
    ref = torch.nn.functional.avg_pool2d(torch.rand(1, 1, 128, 128), 5, 1, 2)
    gt = torch.zeros(1, 2, 128, 128)
    gt[:, 0], gt[:, 1] = 4.0, -3.0
    return ref, warp(ref, gt), gt


def test_warm_start_from_ground_truth_beats_zero_start():
    ref, deformed, gt = _shifted_pair()
    net = RAFTRegistrar(num_iters=1).eval()  # untrained: one update barely moves the flow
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


def test_classical_initialiser_starts_from_its_flow():
    ref, deformed, gt = _shifted_pair()
    err = lambda f: float((f - gt)[..., 16:-16, 16:-16].norm(dim=1).mean())  # noqa: E731
    plain = RAFTRegistrar(num_iters=1).eval()
    refined = RAFTRegistrar(num_iters=1, init_method="dis").eval()
    refined.load_state_dict(plain.state_dict())
    with torch.no_grad():
        assert err(refined(deformed, ref)) < 0.5 * err(plain(deformed, ref))
    assert refined.config["init_method"] == "dis"
    with pytest.raises(ValueError, match="init_method"):
        RAFTRegistrar(init_method="lucas_kanade")
    with pytest.raises(ValueError, match="init_options: .* without an init_method"):
        RAFTRegistrar(init_options={"variational_alpha": 40.0})
    tuned = RAFTRegistrar(num_iters=1, init_method="dis", init_options={"variational_alpha": 40.0})
    assert tuned.initialiser._dis.getVariationalRefinementAlpha() == 40.0
    assert tuned.config["init_options"] == {"variational_alpha": 40.0}


def test_guide_seeds_the_classical_method_and_stays_frozen(tmp_path):
    from usflow.baselines.opencv import DISRegistrar
    from usflow.filters import gaussian_smooth
    from usflow.registration import load_registrar

    ref, deformed, _ = _shifted_pair()
    torch.manual_seed(2)
    guide_file = save_registrar(RAFTRegistrar(num_iters=2), tmp_path / "guide.pt")
    guided = RAFTRegistrar(num_iters=1, init_method="dis", guide=guide_file, guide_sigma=4.0).train()
    assert not guided.guide.training and not any(p.requires_grad for p in guided.guide.parameters())
    assert guided.trainable and guided.config["guide"] == guided.guide.config
    with torch.no_grad():
        seed = gaussian_smooth(guided.guide(deformed, ref), 4.0)
        expected = DISRegistrar()(deformed, ref, flow_init=seed)
        torch.testing.assert_close(guided._initial_flow(deformed, ref), expected)
    # a checkpoint of the guided network rebuilds it, guide weights included
    rebuilt = load_registrar(save_registrar(guided, tmp_path / "guided.pt"))
    guided.eval()
    with torch.no_grad():
        torch.testing.assert_close(rebuilt(deformed, ref), guided(deformed, ref))
    with pytest.raises(ValueError, match="guide_sigma, output_sigma"):
        RAFTRegistrar(output_sigma=-1.0)
    classical = tmp_path / "dis.pt"
    torch.save({"registrar": {"target": "usflow.baselines.opencv.DISRegistrar", "kwargs": {}}, "state_dict": {}}, classical)
    with pytest.raises(ValueError, match="model.net.guide=.*expected a U-RAFT checkpoint"):
        RAFTRegistrar(guide=str(classical))


def test_output_smoothing_is_applied_to_every_iteration():
    from usflow.filters import gaussian_smooth

    ref, deformed, _ = _shifted_pair()
    torch.manual_seed(3)
    plain = RAFTRegistrar(num_iters=2).eval()
    smooth = RAFTRegistrar(num_iters=2, output_sigma=3.0).eval()
    smooth.load_state_dict(plain.state_dict())
    with torch.no_grad():
        for a, b in zip(plain.iterations(deformed, ref), smooth.iterations(deformed, ref)):
            torch.testing.assert_close(b, gaussian_smooth(a, 3.0))
            assert (b[..., 1:] - b[..., :-1]).abs().mean() < (a[..., 1:] - a[..., :-1]).abs().mean()


def test_final_refinement_changes_the_output_not_the_iterations(tmp_path):
    from usflow.baselines.opencv import VariationalRefinementRegistrar
    from usflow.registration import load_registrar

    ref, deformed, _ = _shifted_pair()
    torch.manual_seed(4)
    plain = RAFTRegistrar(num_iters=2).eval()
    steps = [{"alpha": 20.0, "gamma": 0.0}, {"alpha": 12.0}]
    polished = RAFTRegistrar(num_iters=2, final_refinement=steps).eval()
    polished.load_state_dict(plain.state_dict())
    assert polished.config["final_refinement"] == steps
    with torch.no_grad():
        for a, b in zip(plain.iterations(deformed, ref), polished.iterations(deformed, ref)):
            torch.testing.assert_close(a, b)
        last = plain(deformed, ref)
        first = VariationalRefinementRegistrar(alpha=20.0, gamma=0.0)(deformed, ref, flow_init=last)
        expected = VariationalRefinementRegistrar(alpha=12.0)(deformed, ref, flow_init=first)
        assert not torch.allclose(first, last) and not torch.allclose(expected, first)  # both steps act, in order
        torch.testing.assert_close(polished(deformed, ref), expected)
        rebuilt = load_registrar(save_registrar(polished, tmp_path / "polished.pt"))
        torch.testing.assert_close(rebuilt(deformed, ref), expected)
    with pytest.raises(ValueError, match="iterations"):
        RAFTRegistrar(final_refinement=[{"iterations": 0}])
    with pytest.raises(ValueError, match="final_refinement: expected a list"):
        RAFTRegistrar(final_refinement={"alpha": 12.0})
