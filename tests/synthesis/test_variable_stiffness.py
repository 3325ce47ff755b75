"""K_var: the force grid a rollout walks, what the model is shown, masks warped by the flow branch, and the
checkpoint round trip."""

import pytest
import torch

from usflow.models.phyugen import PhyUGen
from usflow.synthesis import ForcePair, VariableStiffness, force_grid, warp_mask
from usflow.synthesis.variable_stiffness import load_variable_stiffness
from usflow.tasks.synthesis import SynthesisTask


def _pair(size=32):
    torch.manual_seed(0)
    mask = torch.zeros(size, size, dtype=torch.int64)
    mask[8:16, 8:20] = 1
    return ForcePair(reference=torch.rand(1, size, size), deformed=torch.rand(1, size, size), flow=torch.randn(2, size, size),
                     force_reference=2.0, force_deformed=10.4, reference_mask=mask)


def _model():
    torch.manual_seed(1)
    return PhyUGen(nf=8, lstm_hidden=(16,))


def test_the_grid_walks_through_every_requested_force_in_bounded_steps():
    grid = force_grid(2.0, 10.4, [4.0, 13.0, 22.0, 10.4], max_step_n=1.0)
    steps = grid.forces[1:] - grid.forces[:-1]
    assert float(grid.forces[0]) == 2.0 and float(grid.forces[-1]) == 22.0 and bool((steps > 0).all())
    assert float(steps.max()) <= 1.0 + 1e-5
    assert grid.forces[grid.requested].tolist() == pytest.approx([4.0, 13.0, 22.0, 10.4])
    assert grid.observed.nonzero().flatten().tolist() == [0, grid.deformed]
    assert float(grid.forces[grid.deformed]) == pytest.approx(10.4)
    with pytest.raises(ValueError, match="rolls forward"):
        force_grid(2.0, 10.0, [1.0], max_step_n=1.0)
    with pytest.raises(ValueError, match="max_step_n"):
        force_grid(2.0, 10.0, [4.0], max_step_n=0.0)


def test_the_model_sees_only_the_pair_and_masks_follow_the_flow_branch(monkeypatch):
    model, pair = _model(), _pair()
    seen = {}
    rollout = model.rollout

    def recording(*, images, flows, forces, observed):
        seen.update(images=images, flows=flows, observed=observed)
        return rollout(images=images, flows=flows, forces=forces, observed=observed)

    monkeypatch.setattr(model, "rollout", recording)
    synthesis = VariableStiffness(model).generate(pair, [2.0, 6.0, 18.0])
    observed = seen["observed"]
    assert int(observed.sum()) == 2 and bool(observed[0])
    assert not seen["images"][0, ~observed].any() and not seen["flows"][0, ~observed].any()  # nothing else is given
    d = int(observed.nonzero()[1])
    assert torch.equal(seen["images"][0, d], pair.deformed) and torch.equal(seen["flows"][0, d], pair.flow)
    assert synthesis.images.shape == (3, 1, 32, 32) and synthesis.forces.tolist() == [2.0, 6.0, 18.0]
    assert torch.equal(synthesis.images[0], pair.reference) and not synthesis.flows[0].any()
    assert torch.equal(synthesis.masks, warp_mask(pair.reference_mask, synthesis.flows))
    flow_branch = VariableStiffness(model, branch="flow").generate(pair, [6.0])
    assert flow_branch.images.shape == (1, 1, 32, 32) and not torch.equal(flow_branch.images[0], synthesis.images[1])
    with pytest.raises(ValueError, match="branch"):
        VariableStiffness(model, branch="both")


def test_a_checkpoint_rebuilds_the_same_generator(tmp_path):
    task = SynthesisTask(_model(), max_step_n=0.5)
    checkpoint = {"state_dict": task.state_dict()}
    task.on_save_checkpoint(checkpoint)
    torch.save(checkpoint, tmp_path / "phyugen.ckpt")
    loaded = load_variable_stiffness(tmp_path / "phyugen.ckpt")
    assert loaded.max_step_n == 0.5
    pair = _pair()
    a = VariableStiffness(task.net, max_step_n=0.5).generate(pair, [12.0]).images
    assert torch.equal(loaded.generate(pair, [12.0]).images, a)
    torch.save({"state_dict": {}}, tmp_path / "other.ckpt")
    with pytest.raises(ValueError, match="not a Phy-UGen checkpoint"):
        load_variable_stiffness(tmp_path / "other.ckpt")
