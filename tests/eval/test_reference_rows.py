"""eval.py's honest reference rows, through the real config: the image-blind mean-field prior, the classical chain."""

import numpy as np
import torch

from tests.test_entry_points import TINY_PAIRS, _compose
from usflow.baselines import DISRegistrar, MeanFieldPrior, VariationalRefinementRegistrar
from usflow.cli.evaluate import evaluate
from usflow.data.datasets import ForcePairDataset, PairSpec
from usflow.data.format import read_dataset
from usflow.flow import source_inside
from usflow.pipeline import Pipeline

OTHER_METHODS = [f"~methods.{m}" for m in (
    "farneback", "farneback_by_epe", "farneback_by_criterion", "dis", "dis_by_epe", "dis_by_criterion",
    "demons", "demons_by_epe", "demons_by_criterion", "classical_chain_by_criterion", "uraft_inverse_consistent")]


def _hand_epe_of_the_mean_train_flow(root) -> float:
    """EPE of the mean train flow at 10 N (train pairs as eval.yaml's data: 2 N → 3..22 N) on the test pair."""
    dataset = read_dataset(root)
    mean = np.mean([seq.load_flow(4) for seq in dataset.split("train")], axis=0)  # frame 4 is 10 N, frame 0's flow 0
    gt = ForcePairDataset(dataset.split("test"), PairSpec(2.0, 10.0))[0]["flow"]
    err = torch.linalg.vector_norm(torch.from_numpy(mean).permute(2, 0, 1) - gt, dim=0)
    return float(err[source_inside(gt)].mean())


def test_mean_field_and_classical_chain_rows(tiny_dataset, tmp_path):
    overrides = [f"data.root={tiny_dataset}", TINY_PAIRS, "callbacks=none", *OTHER_METHODS]
    cfg = _compose("eval", overrides, tmp_path / "eval")
    assert list(cfg.methods) == ["identity", "mean_field", "classical_chain_by_epe"]
    rows = evaluate(cfg)
    by = {(r["method"].replace("_by_epe", ""), r["pair_set"]): r for r in rows}
    assert {m for m, _ in by} == {"identity", "mean_field", "classical_chain", "ground truth"}
    hand = _hand_epe_of_the_mean_train_flow(tiny_dataset)
    assert np.isclose(by[("mean_field", "pairs_2N_10N")]["epe"], hand, atol=1e-5)
    for pair_set in ("pairs_2N_10N", "pairs_2N_22N"):
        assert by[("classical_chain", pair_set)]["epe"] < 0.2 * by[("identity", pair_set)]["epe"]
        assert by[("mean_field", pair_set)]["epe"] != by[("identity", pair_set)]["epe"]


def test_the_configs_build_the_prior_on_the_train_split_and_the_chain_as_a_pipeline(tiny_dataset, tmp_path):
    from hydra.utils import instantiate

    cfg = _compose("eval", [f"data.root={tiny_dataset}", *OTHER_METHODS], tmp_path)
    prior = instantiate(cfg.methods.mean_field).net
    assert isinstance(prior, MeanFieldPrior) and prior.config["reference_force_n"] == 2.0
    assert prior.forces.tolist() == [4.0, 6.0, 8.0, 10.0, 12.0]  # the train split's deformed forces (3..22 N)
    chain = instantiate(cfg.methods.classical_chain_by_epe)
    assert chain.name == "classical_chain_by_epe" and isinstance(chain.net, Pipeline)
    assert [type(s) for s in chain.net.stages] == [DISRegistrar, DISRegistrar, VariationalRefinementRegistrar]
    assert [s.config.get("finest_scale") for s in chain.net.stages[:2]] == [None, 0]
    # the settings tuned on validation (docs/registration.md), not the registrars' defaults
    assert chain.net.stages[1].config["variational_alpha"] == 40.0 and chain.net.stages[2].config["alpha"] == 20.0
