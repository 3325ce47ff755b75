"""U-Net segmentation end to end on the tiny dataset: `train.py model=unet data=segmentation` (its recipe's
experiment, composed with Hydra) trains, validates by vessel IoU, tests by force bin and writes the results table."""

import re
from pathlib import Path

import pytest
import torch

from usflow.cli.common import compose_config
from usflow.cli.recipe import load_recipe, recipe_name
from usflow.cli.train import train
from usflow.models.unet import VesselSegmenter

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY = ["model.net.channels=[8,16]", "model.net.num_res_units=1", "data.image_size=32", "trainer.max_steps=4",
        "logger=csv"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from .conftest import write_tiny_dataset

    root = write_tiny_dataset(tmp_path_factory.mktemp("data") / "tiny")
    out = tmp_path_factory.mktemp("unet")
    overrides = load_recipe(CONFIGS / "recipes" / "unet.yaml")[0].overrides
    command = ["data=segmentation", f"data.root={root}", *TINY, "recipe=null"]  # `train.py model=unet data=...`
    cfg = compose_config(CONFIGS, "train", [*overrides, *command], out)
    return cfg, out, train(cfg)


def test_model_unet_runs_its_recipe():
    assert recipe_name({"recipe": "auto"}, {"model": "unet", "experiment": None}) == "unet"
    (stage,) = load_recipe(CONFIGS / "recipes" / "unet.yaml")
    assert "experiment=unet" in stage.overrides


def test_the_experiment_checkpoints_by_vessel_iou_at_128_px(tmp_path):
    cfg = compose_config(CONFIGS, "train", ["experiment=unet"], tmp_path)
    assert cfg.optimized_metric == "val/vessel_iou" and cfg.callbacks.model_checkpoint.monitor == "val/vessel_iou"
    assert cfg.data.image_size == 128 and cfg.data.batch_size == 8 and cfg.callbacks.get("registration_figures") is None
    assert cfg.model.net.channels == [16, 32, 64, 128] and cfg.model.optimizer.lr == 1e-3


def test_training_validates_by_vessel_iou_and_tests_by_force_bin(trained):
    cfg, out, metrics = trained
    assert 0.0 <= metrics["val/vessel_iou"] <= 1.0 and "train/dice" in metrics and "val/iou_vein" in metrics
    assert "test/all/vessel_iou" in metrics and "test/8–12 N/vessel_iou" in metrics
    table = (out / "results.md").read_text()
    assert "vessel IoU" in table and "vein IoU" in table and "| unet | all | 6 |" in table
    assert "| unet | 2–6 N | 3 |" in table and "| unet | 8–12 N | 3 |" in table


def test_the_best_checkpoint_rebuilds_the_segmenter(trained):
    _, out, _ = trained
    checkpoint = torch.load(out / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=False)
    record = checkpoint["segmenter"]
    net = VesselSegmenter(**record["kwargs"])
    net.load_state_dict({k.removeprefix("net."): v for k, v in checkpoint["state_dict"].items()
                         if k.startswith("net.")})
    assert record["target"] == "usflow.models.unet.VesselSegmenter" and record["image_size"] == 32
    assert net.predict(torch.rand(1, 1, 32, 32)).shape == (1, 32, 32)


def test_the_command_in_the_table51_recipe_composes_and_runs_the_recipe(tmp_path):
    """The command seg_table51.yaml's header gives, each swept list at its first value, composes as train.py
    would and picks the recipe."""
    lines = (CONFIGS / "recipes" / "seg_table51.yaml").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if "python train.py -m" in line)
    command = " ".join(line.lstrip("# ").rstrip("\\ ") for line in lines[start:start + 2]).split("train.py -m ")[1]
    overrides = [o.split(",")[0] for o in command.split() if not o.startswith("hydra.")]
    cfg = compose_config(CONFIGS, "train", overrides, tmp_path)
    assert cfg.data.train_set == "d2" and cfg.seed == 0
    assert recipe_name(cfg, {"model": "unet", "experiment": "seg_table51"}) == "seg_table51"


def test_table51_from_the_recipe_runs_of_two_training_sets(tmp_path):
    """`train.py -m experiment=seg_table51 recipe=seg_table51 data.train_set=d2,d2_d10_kconst seed=0` (each job's
    stage composed as the recipe does), then `eval.py task=segmentation`: one table row per training set, IoU per force bin."""
    from omegaconf import OmegaConf

    from usflow.baselines.opencv import DISRegistrar
    from usflow.cli.recipe import stage_configs, stage_state
    from usflow.cli.segmentation import evaluate_segmentation
    from usflow.data.synthetic_export import export_synthetic
    from usflow.synthesis import ConstantStiffness

    from .conftest import write_tiny_dataset

    root = write_tiny_dataset(tmp_path / "tiny")
    kconst = export_synthetic(tmp_path / "kconst", root, ConstantStiffness(), DISRegistrar(), forces=[6.0, 14.0],
                              progress=False)
    stages = load_recipe(CONFIGS / "recipes" / "seg_table51.yaml")
    data = [f"data.root={root}", f"data.synthetic.kconst={kconst}", "trainer.val_check_interval=2"]
    for job, train_set in enumerate(("d2", "d2_d10_kconst")):
        (cfg,) = stage_configs(CONFIGS, stages, [f"data.train_set={train_set}", "seed=0", *data, *TINY], tmp_path / "sweep" / str(job))
        assert cfg.paths.output_dir == str(tmp_path / "sweep" / str(job) / "training") and stage_state(cfg) == "new"
        train(cfg)
        assert stage_state(cfg) == "done"  # a rerun of the command skips it
    rows = evaluate_segmentation(OmegaConf.create({"paths": {"output_dir": str(tmp_path / "eval")},
                                                   "segmentation": {"runs": str(tmp_path / "sweep"), "test_root": str(root),
                                                                    "figure_sets": ["d2", "d2_d10_kconst"]}}))
    assert [r["method"] for r in rows if r["pair_set"] == "all"] == ["d2", "d2_d10_kconst"]
    table = (tmp_path / "eval" / "table51.md").read_text().splitlines()
    assert table[0].startswith("| training set | seeds | val vessel IoU (2, 10 N) | vessel IoU, all | 2–6 N | 8–12 N |")
    assert re.match(r"\| d2 \| 1 \| 0\.\d{3} \| 0\.\d{3} \| ", table[2])  # the run's validation score, then the test's
    assert table[3].startswith("| d2_d10_kconst | 1 | 0.")
    assert (tmp_path / "eval" / "fig58_prediction.png").stat().st_size > 0
