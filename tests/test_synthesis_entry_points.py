"""Phy-UGen end to end on the tiny dataset: `train.py model=phyugen` (its recipe's experiment, composed with Hydra),
`eval.py task=synthesis` with the trained checkpoint, and `generate.py dataset=synthetic_kvar` read back."""

from pathlib import Path

import numpy as np
import pytest
import torch

from usflow.cli.common import compose_config
from usflow.cli.evaluate import evaluate
from usflow.cli.generate import generate
from usflow.cli.recipe import load_recipe, recipe_name
from usflow.cli.train import train
from usflow.data.format import read_dataset
from usflow.synthesis.variable_stiffness import load_variable_stiffness

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY_DATA = ["data.registrar._target_=usflow.baselines.DISRegistrar", "~data.registrar.checkpoint", "data.image_size=64",
             "data.train_window.length=5", "data.batch_size=2"]
TINY_NET = ["model.net.nf=8", "model.net.lstm_hidden=[16]"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from .conftest import write_tiny_dataset

    root = write_tiny_dataset(tmp_path_factory.mktemp("data") / "tiny")
    out = tmp_path_factory.mktemp("phyugen")
    overrides = load_recipe(CONFIGS / "recipes" / "phyugen.yaml")[0].overrides
    cfg = compose_config(CONFIGS, "train", [*overrides, f"data.root={root}", *TINY_DATA, *TINY_NET, "trainer.max_steps=6",
                                            "trainer.check_val_every_n_epoch=1", "logger=csv", "recipe=null"], out)
    metrics = train(cfg)
    return root, out, metrics


def test_model_phyugen_runs_its_recipe():
    assert recipe_name({"recipe": "auto"}, {"model": "phyugen", "experiment": None}) == "phyugen"
    (stage,) = load_recipe(CONFIGS / "recipes" / "phyugen.yaml")
    assert "experiment=phyugen" in stage.overrides


def test_training_validates_by_generated_frames_and_tests_by_force_band(trained):
    root, out, metrics = trained
    assert 0.0 < metrics["val/ssim"] <= 1.0 and "val/ssim_extrapolation" in metrics and "val/vessel_iou" in metrics
    table = (out / "results.md").read_text()
    assert "up to the pair" in table and "beyond the pair" in table and "PSNR" in table
    checkpoint = out / "checkpoints" / "last.ckpt"
    generator = load_variable_stiffness(checkpoint)
    assert generator.max_step_n == 1.0 and generator.model.image_branch is not None


def test_eval_synthesis_writes_the_table_plots_and_examples(trained, tmp_path):
    root, out, _ = trained
    cfg = compose_config(CONFIGS, "eval", ["task=synthesis", f"synthesis.data.root={root}",
                                           *[o.replace("data.", "synthesis.data.", 1) for o in TINY_DATA],
                                           f"synthesis.checkpoint={out / 'checkpoints' / 'last.ckpt'}",
                                           "synthesis.forces=[2,4,6,8,10,12]"], tmp_path)
    values = evaluate(cfg)
    assert set(values) == {"kconst", "kconst_ground_truth_flow", "nearest_real_frame", "kvar", "kvar_flow_branch"}
    # the tiny dataset's displacement is linear in force: Eq 5.1 with the true flow reproduces every frame
    assert min(v for f in (4.0, 6.0, 8.0, 12.0) for v in values["kconst_ground_truth_flow"][f]["ssim"]) > 0.98
    assert values["kconst_ground_truth_flow"][4.0]["ssim"][0] > values["nearest_real_frame"][4.0]["ssim"][0]
    md = (tmp_path / "synthesis.md").read_text()
    assert "**SSIM**" in md and "**vessel IoU**" in md and "| kvar |" in md
    for name in ("synthesis_ssim.png", "synthesis_psnr.png", "synthesis_vessel_iou.png", "synthesis_examples.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_generate_synthetic_kvar_writes_a_readable_dataset(trained, tmp_path):
    root, out, _ = trained
    with pytest.raises(ValueError, match="checkpoint"):
        generate(compose_config(CONFIGS, "generate", ["dataset=synthetic_kvar", f"out_dir={tmp_path / 'none'}",
                                                      f"source={root}"], tmp_path))
    overrides = ["dataset=synthetic_kvar", f"out_dir={tmp_path / 'kvar'}", f"source={root}", "dataset.image_size=64",
                 f"checkpoint={out / 'checkpoints' / 'last.ckpt'}", "dataset.forces=[4,12]",
                 "dataset.registrar._target_=usflow.baselines.DISRegistrar", "~dataset.registrar.checkpoint"]
    dataset = read_dataset(generate(compose_config(CONFIGS, "generate", overrides, tmp_path)))
    sequence = dataset.split("train")[0]
    assert dataset.info.generator["method"] == "kvar" and sequence.force_n.tolist() == [4.0, 12.0]
    assert sequence.has_masks and torch.from_numpy(sequence.load_image(1)).shape == (64, 64)
    # dataset.branch=flow: the flow branch's warp(I_2N, u'), the warp its masks are made with
    flow_branch = read_dataset(generate(compose_config(CONFIGS, "generate", [
        *overrides, f"out_dir={tmp_path / 'kvar_flow'}", "dataset.branch=flow"], tmp_path)))
    assert flow_branch.info.generator["method"] == "kvar_flow_branch"
    other = flow_branch.split("train")[0]
    assert np.array_equal(other.load_mask(1), sequence.load_mask(1))  # the same masks, other images
    assert not np.array_equal(other.load_image(1), sequence.load_image(1))
