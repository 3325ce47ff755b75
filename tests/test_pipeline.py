"""The registration pipeline: stages chained through their warm starts, recorded and rebuilt."""

import numpy as np
import pytest
import torch

from tests.conftest import save_registrar, smooth_field
from usflow.baselines import DISRegistrar, IdentityRegistrar, VariationalRefinementRegistrar
from usflow.flow import warp
from usflow.pipeline import Pipeline
from usflow.registration import load_registrar


def _pair(size=96, seed=0):
    rng = np.random.default_rng(seed)
    from scipy.ndimage import gaussian_filter

    reference = gaussian_filter(rng.random((size, size)), 1.2)
    reference = (reference - reference.min()) / np.ptp(reference)
    flow = smooth_field(size, rng, amplitude=2.5)
    deformed = warp(reference.astype(np.float32), flow)
    as_t = lambda a: torch.from_numpy(np.asarray(a, np.float32))[None, None]  # noqa: E731
    return as_t(deformed), as_t(reference), torch.from_numpy(flow).permute(2, 0, 1)[None]


def test_each_stage_starts_from_the_previous_flow():
    deformed, reference, _ = _pair()
    dis, refine = DISRegistrar(finest_scale=0), VariationalRefinementRegistrar(alpha=12.0)
    chained = Pipeline(stages=[dis, refine])(deformed, reference)
    by_hand = refine(deformed, reference, flow_init=dis(deformed, reference))
    assert torch.equal(chained, by_hand)
    assert not torch.equal(chained, dis(deformed, reference))


def test_a_chain_lowers_the_error_of_its_first_stage():
    deformed, reference, truth = _pair(seed=1)
    first = DISRegistrar(preset="ultrafast")
    chain = Pipeline(stages=[first, DISRegistrar(finest_scale=0), VariationalRefinementRegistrar(alpha=10.0)])
    err = lambda f: float(torch.linalg.vector_norm(f - truth, dim=1).mean())  # noqa: E731
    assert err(chain(deformed, reference)) < err(first(deformed, reference))


def test_records_rebuild_the_same_pipeline(tmp_path):
    deformed, reference, _ = _pair(seed=2)
    chain = Pipeline(stages=[DISRegistrar(variational_alpha=40.0), VariationalRefinementRegistrar(alpha=12.0, gamma=0.0)])
    assert chain.config["stages"][0]["kwargs"]["variational_alpha"] == 40.0
    rebuilt = load_registrar(save_registrar(chain, tmp_path / "chain.pt"))
    assert isinstance(rebuilt, Pipeline)
    assert torch.equal(rebuilt(deformed, reference), chain(deformed, reference))


@pytest.mark.parametrize(
    "stages, message",
    [([], "non-empty list"), ({"target": "x"}, "non-empty list"), ([{"kwargs": {}}], "record"),
     ([{"target": "usflow.flow.warp"}], "not a Registrar"), ([{"target": "usflow.nothing.Here"}], "no registrar class")],
)
def test_bad_stages_are_refused_in_one_line(stages, message):
    with pytest.raises(ValueError, match=message):
        Pipeline(stages=stages)


def test_an_identity_first_stage_gives_the_next_stage_zero():
    deformed, reference, _ = _pair(seed=3)
    out = Pipeline(stages=[IdentityRegistrar(), VariationalRefinementRegistrar()])(deformed, reference)
    assert torch.equal(out, VariationalRefinementRegistrar()(deformed, reference))


def test_identity_then_dis_equals_dis():
    deformed, reference, _ = _pair(seed=4)
    assert torch.equal(Pipeline(stages=[IdentityRegistrar(), DISRegistrar()])(deformed, reference), DISRegistrar()(deformed, reference))


def test_flow_smoothing_stage_blurs_the_incoming_flow_only():
    from usflow.baselines import FlowSmoothing
    from usflow.filters import gaussian_smooth

    deformed, reference, truth = _pair(seed=5)
    noisy = truth + torch.randn_like(truth)
    out = FlowSmoothing(sigma=3.0)(deformed, reference, flow_init=noisy)
    torch.testing.assert_close(out, gaussian_smooth(noisy, 3.0))
    assert float((out - truth).norm(dim=1).mean()) < 0.5 * float((noisy - truth).norm(dim=1).mean())
    assert torch.equal(FlowSmoothing(sigma=3.0)(deformed, reference), torch.zeros_like(truth))
    with pytest.raises(ValueError, match="sigma"):
        FlowSmoothing(sigma=-1.0)


def _guided_pipeline(tmp_path):
    """frozen network → smoothing → DIS → a trainable network: model=uraft_guided's shape, tiny."""
    from usflow.baselines import FlowSmoothing
    from usflow.models.raft import RAFTRegistrar
    from usflow.registration import frozen_registrar

    torch.manual_seed(0)
    guide = frozen_registrar(save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "guide.pt"))
    return Pipeline(stages=[guide, FlowSmoothing(sigma=4.0), DISRegistrar(), RAFTRegistrar(num_iters=2)])


def test_training_a_pipeline_trains_its_one_network_from_the_stages_before_it(tmp_path):
    deformed, reference, _ = _pair(size=64, seed=6)
    chain = _guided_pipeline(tmp_path).train()
    guide, _, dis, learned = chain.stages
    assert chain.learned_stage == 3 and chain.trainable
    assert not guide.training and learned.training  # frozen stages stay in eval mode
    assert not any(p.requires_grad for p in guide.parameters())
    flows = chain.iterations(deformed, reference)
    with torch.no_grad():
        start = Pipeline(stages=list(chain.stages[:3]))(deformed, reference)
    expected = learned.iterations(deformed, reference, flow_init=start)
    assert len(flows) == 2 and all(torch.equal(a, b) for a, b in zip(flows, expected))
    flows[-1].abs().mean().backward()
    assert all(p.grad is None for p in guide.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in learned.parameters())


def test_a_trained_pipeline_round_trips_through_its_checkpoint(tmp_path):
    deformed, reference, _ = _pair(size=64, seed=7)
    chain = _guided_pipeline(tmp_path).eval()
    rebuilt = load_registrar(save_registrar(chain, tmp_path / "chain.pt"))
    assert [type(s).__name__ for s in rebuilt.stages] == ["RAFTRegistrar", "FlowSmoothing", "DISRegistrar", "RAFTRegistrar"]
    with torch.no_grad():
        assert torch.equal(rebuilt(deformed, reference), chain(deformed, reference))


def test_training_needs_exactly_one_learned_stage(tmp_path):
    from usflow.models.raft import RAFTRegistrar

    deformed, reference, _ = _pair(size=64, seed=8)
    for stages, message in (([DISRegistrar()], "got none"), ([RAFTRegistrar(num_iters=1), RAFTRegistrar(num_iters=1)], "got RAFTRegistrar, RAFTRegistrar")):
        with pytest.raises(ValueError, match=f"exactly one stage with trainable parameters, {message}"):
            Pipeline(stages=stages).iterations(deformed, reference)


def test_stages_get_the_conditions_they_name():
    from usflow.baselines.base import Registrar

    class ForceScaled(Registrar):
        """Zero flow plus the deformed force, to see which conditions arrive."""

        conditions = ("force_deformed",)
        config = {}

        def forward(self, deformed, reference, flow_init=None, *, force_deformed):
            base = torch.zeros(deformed.shape[0], 2, *deformed.shape[-2:]) if flow_init is None else flow_init
            return base + force_deformed.view(-1, 1, 1, 1)

    deformed, reference, _ = _pair(size=32, seed=9)
    chain = Pipeline(stages=[ForceScaled(), VariationalRefinementRegistrar(iterations=1), ForceScaled()])
    assert chain.conditions == ("force_deformed",)
    out = chain(deformed, reference, force_deformed=torch.tensor([2.0]))
    assert float(out.mean()) > 3.0  # both force stages added theirs; the refinement took none


def test_guided_chain_weights_converted_from_the_old_format(tmp_path):
    """weights/convert_guided_chain.py: an old RAFTRegistrar record with a guide becomes the same pipeline."""
    import importlib.util
    from pathlib import Path

    from usflow.models.raft import RAFTRegistrar

    spec = importlib.util.spec_from_file_location("convert", Path(__file__).parents[1] / "weights" / "convert_guided_chain.py")
    convert = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(convert)
    torch.manual_seed(1)
    inner, outer = RAFTRegistrar(num_iters=1), RAFTRegistrar(num_iters=1)
    raft_kwargs = {"variant": "raft_small", "num_iters": 1, "min_size": 128}
    old = {
        "registrar": {"target": convert.RAFT_TARGET, "kwargs": {
            **raft_kwargs, "init_method": "dis", "init_options": {"variational_alpha": 40.0}, "guide_sigma": 4.0,
            "output_sigma": 0.0, "final_refinement": [{"alpha": 12.0}],
            "guide": {**raft_kwargs, "init_method": None, "init_options": {}, "guide": None, "final_refinement": []}}},
        "state_dict": {**{f"net.raft.{k}": v for k, v in outer.raft.state_dict().items()},
                       **{f"net.guide.raft.{k}": v for k, v in inner.raft.state_dict().items()}},
    }
    torch.save(old, tmp_path / "old.pt")
    new = load_registrar(convert.convert(tmp_path / "old.pt", tmp_path / "new.pt", name="uraft+dis+vr"))
    assert [type(s).__name__ for s in new.stages] == [
        "RAFTRegistrar", "FlowSmoothing", "DISRegistrar", "RAFTRegistrar", "VariationalRefinementRegistrar"]
    assert new.stages[2].config["variational_alpha"] == 40.0 and new.stages[1].config["sigma"] == 4.0
    assert all(torch.equal(a, b) for a, b in zip(inner.state_dict().values(), new.stages[0].state_dict().values()))
    assert all(torch.equal(a, b) for a, b in zip(outer.state_dict().values(), new.stages[3].state_dict().values()))
    with pytest.raises(FileExistsError):
        convert.convert(tmp_path / "old.pt", tmp_path / "new.pt", name="again")
    with pytest.raises(ValueError, match="does not take the recorded options"):
        load_registrar(tmp_path / "old.pt")  # the old format itself: a one-line error naming the options
