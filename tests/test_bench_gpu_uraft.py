"""bench/gpu_uraft.py's CPU smoke run: U-RAFT's recipe for two losses (the loss-independent stages trained once),
resumed, then the table; and how it sets each stage's length."""

from argparse import Namespace

import pytest

from usflow.cli.recipe import load_recipe

from .conftest import bench_script
from .test_entry_points import TINY_PAIRS

STAGES = ("pretraining", "pretraining_fluid", "finetuning")


@pytest.fixture
def schedule(monkeypatch):
    return bench_script("gpu_uraft", monkeypatch)


def test_smoke_schedule_trains_the_recipe_per_loss_and_writes_one_table(schedule, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "run"
    data = [f"data.root={tiny_dataset}", TINY_PAIRS]
    argv = ["--out", str(out), "--cpu", "--seeds", "1", "--losses", "us", "cyclic", "--steps-scale", "0.0005",
            "--batch", "2", "--crop", "48", "--methods", "identity", "--train", *data, "model.net.num_iters=2", "test=false", "--eval", *data]
    schedule(*argv)
    for stage in STAGES:
        assert (out / "us_seed1" / stage / "checkpoints" / "last.ckpt").is_file()
    for stage in STAGES[:2]:  # the cyclic run starts from the us run's pre-training: a link, not a second training
        assert (out / "cyclic_seed1" / stage).is_symlink()
        assert (out / "cyclic_seed1" / stage).resolve() == (out / "us_seed1" / stage).resolve()
    assert (out / "cyclic_seed1" / "finetuning" / "checkpoints" / "best.ckpt").is_file()
    table = (out / "eval" / "registration.md").read_text()
    assert "| uraft_us_seed1 |" in table and "| uraft_cyclic_seed1 |" in table and "| identity |" in table and "dis" not in table
    log = (out / "schedule.md").read_text()
    assert "| us_seed1 | pretraining 1 + pretraining_fluid 1 + finetuning 1 |" in log  # 1800, 1200 and 400 steps × 0.0005
    assert "| cyclic_seed1 | finetuning (the rest linked) |" in log
    capsys.readouterr()
    with pytest.raises(SystemExit):  # its table is written: a finished schedule, refused before anything trains
        schedule(*argv)
    assert f"--out {out}: holds a finished schedule" in capsys.readouterr().err


def test_each_stage_gets_the_trainer_its_length_and_a_validation_every_quarter(schedule):
    recipe = load_recipe(schedule.module.CONFIGS / "recipes" / "uraft.yaml")
    args = Namespace(cpu=False, precision="bf16-mixed", steps_scale=4.0, steps=["finetuning=1000"], batch=16, crop=None, workers=8)
    stages = schedule.module.gpu_stages(args, recipe, schedule.module.stage_steps(args, recipe, [1800, 1200, 400]))
    assert [s.name for s in stages] == list(STAGES)
    pretraining, fluid, finetuning = (s.overrides for s in stages)
    assert pretraining[: len(recipe[0].overrides)] == recipe[0].overrides  # the recipe's own settings, then ours
    assert {"trainer=gpu", "trainer.precision=bf16-mixed", "data.batch_size=16", "data.num_workers=8", "trainer.max_steps=7200",
            "trainer.val_check_interval=1800"} <= set(pretraining)
    assert "trainer.max_steps=4800" in fluid and "trainer.max_steps=1000" in finetuning
    assert not any(o.startswith("data.train_crop=") for o in pretraining)  # no --crop: the recipe's crop
    with pytest.raises(SystemExit, match="--steps warmup=5: expected STAGE=N with STAGE one of finetuning, pretraining"):
        schedule.module.stage_steps(Namespace(steps=["warmup=5"], steps_scale=1.0), recipe, [1800, 1200, 400])


def test_the_long_recipe_sets_its_third_pre_training_stage_by_name(schedule):
    recipe = load_recipe(schedule.module.CONFIGS / "recipes" / "uraft_long.yaml")
    args = Namespace(steps=["pretraining_more=9000"], steps_scale=2.0)
    assert schedule.module.stage_steps(args, recipe, [1800, 1200, 2400, 400]) == [3600, 2400, 9000, 800]
