"""Recipes: a model trained in stages (usflow.cli.recipe), e.g. `python train.py model=uraft loss=cyclic`."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf, open_dict

from usflow.cli.common import compose_config
from usflow.cli.recipe import (Stage, estimate_minutes, export_product, link_earlier_stages, load_recipe, product_checkpoint, recipe_file, recipe_name,
                               run_recipe, stage_configs, stage_state)

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
URAFT = load_recipe(CONFIGS / "recipes" / "uraft.yaml")


def test_model_uraft_without_an_experiment_runs_the_uraft_recipe():
    auto = {"recipe": "auto"}
    assert recipe_name(auto, {"model": "uraft", "experiment": None}) == "uraft"
    assert recipe_name(auto, {"model": "uraft", "experiment": "uraft_phantom"}) is None
    assert recipe_name(auto, {"model": "dis", "experiment": None}) is None
    assert recipe_name(auto, {"model": "flownet", "experiment": None}) == "flownet"
    assert recipe_name({"recipe": None}, {"model": "uraft", "experiment": None}) is None
    assert recipe_name({"recipe": "uraft"}, {"model": "dis", "experiment": None}) == "uraft"


def test_the_loss_and_other_settings_reach_the_fine_tuning_and_only_the_seed_and_data_reach_pretraining(tmp_path):
    user = ["model=uraft", "loss=cyclic", "seed=3", "data.root=/my/data", "trainer.max_steps=7", "paths.output_dir=x"]
    pretraining, fluid, finetuning = stage_configs(CONFIGS, URAFT, user, tmp_path)
    assert pretraining.data._target_.endswith("TextureMotionDataModule") and pretraining.loss._target_.endswith("SupervisedFlowLoss")
    assert pretraining.seed == 3 and pretraining.data.root == "/my/data" and pretraining.trainer.max_steps == 1800
    assert pretraining.paths.output_dir == str(tmp_path / "pretraining") and not pretraining.test
    assert finetuning.loss.kind == "cyclic" and finetuning.loss.teacher_weight > 0 and finetuning.data.teacher is not None
    assert finetuning.trainer.max_steps == 7 and finetuning.seed == 3 and finetuning.model.optimizer.lr == 1.0e-4
    assert fluid.data.fluid_probability == 0.4 and fluid.seed == 3 and fluid.trainer.max_steps == 1200
    assert fluid.model.net.pretrained == str(tmp_path / "pretraining" / "checkpoints" / "last.ckpt")
    assert finetuning.model.net.pretrained == str(tmp_path / "pretraining_fluid" / "checkpoints" / "last.ckpt")
    assert finetuning.data.train_swap == 0.5 and pretraining.model.net.pretrained is None
    assert [round(m) for m in estimate_minutes(URAFT, [pretraining, fluid, finetuning])] == [52, 35, 3]


def test_a_stage_can_give_its_time_per_step_by_loss():
    stage = Stage("finetuning", ("a=1",), seconds_per_step=2.0, seconds_per_step_by_loss={"cyclic": 3.0})
    runs = [OmegaConf.create({"trainer": {"max_steps": 60}, "loss": {"kind": kind}}) for kind in ("us", "cyclic")]
    without_loss = OmegaConf.create({"trainer": {"max_steps": 60}, "loss": None})
    assert estimate_minutes([stage] * 3, [*runs, without_loss]) == [2.0, 3.0, 2.0]


def test_a_time_by_loss_that_is_not_a_mapping_gets_one_line(tmp_path):
    recipe = tmp_path / "r.yaml"
    recipe.write_text("stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0, seconds_per_step_by_loss: 3.0}]\n")
    with pytest.raises(ValueError, match=r"r.yaml: seconds_per_step_by_loss must be a mapping by loss kind"):
        load_recipe(recipe)


def _fake_checkpoint(cfg, step):
    last = Path(cfg.paths.output_dir) / "checkpoints" / "last.ckpt"
    last.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"global_step": step}, last)


def test_finished_stages_are_skipped_and_an_interrupted_one_is_resumed(tmp_path, capsys):
    stages = [Stage("first", ("experiment=uraft_pretrain", "trainer.max_steps=4"), 60.0),
              Stage("second", ("experiment=uraft_finetune", "trainer.max_steps=4"), 60.0)]
    calls = []

    def fake_train(cfg):
        calls.append((Path(cfg.paths.output_dir).name, cfg.get("ckpt_path"), cfg.model.net.pretrained))
        _fake_checkpoint(cfg, 4)
        return {"val/ssim": 0.5}

    first, second = stage_configs(CONFIGS, stages, [], tmp_path)
    assert stage_state(first) == "new"
    _fake_checkpoint(second, 2)  # the second stage was interrupted at step 2
    assert stage_state(second) == "resume"
    assert run_recipe("test", stages, CONFIGS, [], tmp_path, fake_train) == {"val/ssim": 0.5}
    printed = capsys.readouterr().out
    assert "2 stages, about 8 min" in printed
    assert f"recipe test: the trained network is {tmp_path / 'second' / 'checkpoints' / 'last.ckpt'}" in printed
    first_ckpt = str(tmp_path / "first" / "checkpoints" / "last.ckpt")
    assert calls == [("first", None, None), ("second", str(tmp_path / "second" / "checkpoints" / "last.ckpt"), first_ckpt)]
    assert stage_state(first) == stage_state(second) == "done"
    calls.clear()
    assert run_recipe("test", stages, CONFIGS, [], tmp_path, fake_train) == {} and calls == []  # all done: nothing runs


def test_bad_recipe_files_are_refused_in_one_line(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        load_recipe(tmp_path / "missing.yaml")
    (tmp_path / "empty.yaml").write_text("stages: []\n")
    with pytest.raises(ValueError, match="non-empty list"):
        load_recipe(tmp_path / "empty.yaml")
    (tmp_path / "bad.yaml").write_text("stages:\n  - name: x\n")
    with pytest.raises(ValueError, match="seconds_per_step"):
        load_recipe(tmp_path / "bad.yaml")


def test_a_sweep_runs_every_jobs_stages_in_its_own_folder(tiny_dataset, tmp_path):
    """`python train.py -m recipe=... seed=1,2`: each job composes and runs its stages (Hydra re-initialised inside)."""
    tiny = "test=false, trainer.max_steps=2, trainer.val_check_interval=2, data.batch_size=2, data.train_crop=48, logger=csv"
    recipe = tmp_path / "tiny.yaml"
    recipe.write_text(
        "stages:\n"
        f"  - {{name: a, seconds_per_step: 1, overrides: [experiment=uraft_pretrain, data.train_length=4, model.net.num_iters=2, {tiny}]}}\n"
        f"  - {{name: b, seconds_per_step: 1, overrides: [experiment=uraft_finetune, {tiny}]}}\n"
    )
    sweep = tmp_path / "sweep"
    subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "-m", f"recipe={recipe}", "seed=1,2", f"data.root={tiny_dataset}",
         f"hydra.sweep.dir={sweep}"],
        check=True, capture_output=True, env={**os.environ, "OMP_NUM_THREADS": "1"}, cwd=tmp_path,
    )
    for job, seed in (("0", 1), ("1", 2)):
        for stage in ("a", "b"):
            assert (sweep / job / stage / "checkpoints" / "last.ckpt").is_file()
        config = (sweep / job / "b" / "config.yaml").read_text()
        assert f"seed: {seed}" in config and str(sweep / job / "a" / "checkpoints" / "last.ckpt") in config


def test_flownet_is_trained_by_the_stages_of_uraft(tmp_path):
    flownet = load_recipe(recipe_file("flownet", CONFIGS))
    assert [s.name for s in flownet] == [s.name for s in URAFT]
    configs = stage_configs(CONFIGS, flownet, ["model=flownet", "loss=cyclic", "seed=2"], tmp_path)
    uraft = stage_configs(CONFIGS, URAFT, ["model=uraft", "loss=cyclic", "seed=2"], tmp_path / "u")
    for mine, theirs in zip(configs, uraft):
        assert mine.model.net._target_.endswith("FlowNetRegistrar")
        assert mine.trainer.max_steps == theirs.trainer.max_steps
        assert mine.data._target_ == theirs.data._target_ and mine.loss._target_ == theirs.loss._target_
        assert mine.model.optimizer.lr == theirs.model.optimizer.lr and mine.seed == 2
    assert [c.model.name for c in configs] == ["flownet_pretrained", "flownet_pretrained", "flownet_cyclic"]
    assert configs[2].model.net.pretrained == str(tmp_path / "pretraining_fluid" / "checkpoints" / "last.ckpt")


def test_a_derived_recipe_names_only_its_base_stages(tmp_path):
    (tmp_path / "recipes").mkdir()
    (tmp_path / "recipes" / "base.yaml").write_text("stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0}]\n")
    (tmp_path / "recipes" / "mine.yaml").write_text("base: base\noverrides: [b=2]\nseconds_per_step: {one: 0.5}\n")
    (stage,) = load_recipe(tmp_path / "recipes" / "mine.yaml")
    assert stage.overrides == ("a=1", "b=2") and stage.seconds_per_step == 0.5
    (tmp_path / "recipes" / "bad.yaml").write_text("base: base\nseconds_per_step: {two: 1.0}\n")
    with pytest.raises(ValueError, match="seconds_per_step names 'two', not a stage of 'base'"):
        load_recipe(tmp_path / "recipes" / "bad.yaml")


def test_a_derived_recipe_inserts_its_own_stages_after_the_named_one(tmp_path):
    (tmp_path / "recipes").mkdir()
    (tmp_path / "recipes" / "base.yaml").write_text(
        "stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0}, {name: two, overrides: [a=2], seconds_per_step: 3.0}]\n")
    (tmp_path / "recipes" / "mine.yaml").write_text(
        "base: base\ninsert_after: one\nstages: [{name: more, overrides: [a=9], seconds_per_step: 1.0}]\noverrides: [b=2]\n")
    stages = load_recipe(tmp_path / "recipes" / "mine.yaml")
    assert [(s.name, s.overrides, s.seconds_per_step) for s in stages] == [
        ("one", ("a=1", "b=2"), 2.0), ("more", ("a=9", "b=2"), 1.0), ("two", ("a=2", "b=2"), 3.0)]
    (tmp_path / "recipes" / "bad.yaml").write_text("base: base\ninsert_after: three\nstages: []\n")
    with pytest.raises(ValueError, match=r"bad.yaml: 'stages' \(a list\) go after 'insert_after', one of the stages of 'base'"):
        load_recipe(tmp_path / "recipes" / "bad.yaml")


def test_the_long_recipe_continues_the_fluid_pre_training_before_the_fine_tuning(tmp_path):
    long = load_recipe(recipe_file("uraft_long", CONFIGS))
    assert [s.name for s in long] == ["pretraining", "pretraining_fluid", "pretraining_more", "finetuning"]
    configs = stage_configs(CONFIGS, long, ["model=uraft", "loss=fa_cyclic", "seed=2"], tmp_path)
    shared = stage_configs(CONFIGS, URAFT, ["model=uraft", "loss=fa_cyclic", "seed=2"], tmp_path)
    more = configs[2]
    assert more.model.net.pretrained == str(tmp_path / "pretraining_fluid" / "checkpoints" / "last.ckpt")
    assert more.trainer.max_steps == 2400 and more.data.fluid_probability == 0.4 and more.seed == 2 and not more.test
    assert more.loss._target_.endswith("SupervisedFlowLoss")
    assert configs[3].model.net.pretrained == str(tmp_path / "pretraining_more" / "checkpoints" / "last.ckpt")
    for mine, theirs in zip([configs[0], configs[1], configs[3]], shared):  # the other stages are uraft.yaml's
        assert mine.trainer.max_steps == theirs.trainer.max_steps and mine.loss == theirs.loss and mine.data == theirs.data
    assert round(sum(estimate_minutes(long, configs))) == 201  # fa_cyclic's fine-tuning: 6.5 s per step
    with_us = stage_configs(CONFIGS, long, ["model=uraft", "loss=us", "seed=2"], tmp_path)
    assert round(sum(estimate_minutes(long, with_us))) == 191  # us: 5.0 s per step


def test_runs_that_differ_only_in_the_fine_tuning_link_the_earlier_stages_of_the_first(tmp_path):
    first, other = tmp_path / "us_seed1", tmp_path / "cyclic_seed1"
    (other / "pretraining").mkdir(parents=True)  # a stage already there (the user's) is kept, not replaced
    (other / "pretraining" / "mine.txt").write_text("kept")
    link_earlier_stages(URAFT, first, other)
    assert (other / "pretraining" / "mine.txt").read_text() == "kept" and not (other / "pretraining").is_symlink()
    assert (other / "pretraining_fluid").resolve() == (first / "pretraining_fluid").resolve()
    assert not (other / "finetuning").exists()  # the last stage is each run's own
    pretraining, fluid, finetuning = stage_configs(CONFIGS, URAFT, ["loss=cyclic"], other)
    assert Path(finetuning.model.net.pretrained).resolve() == (first / "pretraining_fluid" / "checkpoints" / "last.ckpt").resolve()


def test_the_users_overrides_reach_the_stages_that_take_them_and_only_those_are_linked_per_run(tmp_path):
    stages = [Stage("pre", ("experiment=uraft_pretrain",), 1.0),
              Stage("tune", ("experiment=uraft_distill",), 1.0, takes_user_overrides=True),
              Stage("more", ("experiment=uraft_distill",), 1.0, takes_user_overrides=True)]
    pre, tune, more = stage_configs(CONFIGS, stages, ["loss=cyclic", "trainer.max_steps=7", "seed=3"], tmp_path)
    assert tune.loss.kind == more.loss.kind == "cyclic" and tune.trainer.max_steps == more.trainer.max_steps == 7
    assert pre.trainer.max_steps != 7 and pre.seed == tune.seed == more.seed == 3
    link_earlier_stages(stages, tmp_path / "first", tmp_path / "other")
    assert sorted(p.name for p in (tmp_path / "other").iterdir()) == ["pre"]  # the loss's stages are each run's own
    (tmp_path / "bad.yaml").write_text("stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0, takes_user_overrides: yes please}]\n")
    with pytest.raises(ValueError, match=r"bad.yaml: takes_user_overrides must be true or false"):
        load_recipe(tmp_path / "bad.yaml")


def test_a_stage_with_a_seed_offset_draws_with_the_commands_seed_plus_it_and_the_others_with_the_seed(tmp_path):
    stages = [Stage("first", ("experiment=uraft_pretrain",), 60.0), Stage("second", ("experiment=uraft_finetune",), 60.0, seed_offset=1)]
    first, second = stage_configs(CONFIGS, stages, ["seed=5"], tmp_path)
    assert (first.seed, second.seed) == (5, 6)
    (tmp_path / "bad.yaml").write_text("stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0, seed_offset: 0.5}]\n")
    with pytest.raises(ValueError, match=r"bad.yaml: seed_offset must be a whole number"):
        load_recipe(tmp_path / "bad.yaml")


def test_the_product_is_exported_with_the_last_stages_test_iterations(tmp_path):
    from usflow.models.raft import RAFTRegistrar
    from usflow.registration import load_registrar, save_registrar

    stages = [Stage("one", ("a=1",), 1.0), Stage("two", ("a=2",), 1.0, test_num_iters=5)]
    (tmp_path / "two" / "checkpoints").mkdir(parents=True)
    save_registrar(RAFTRegistrar(num_iters=2), tmp_path / "two" / "checkpoints" / "last.ckpt")
    weights = export_product(stages, tmp_path, tmp_path / "uraft.pt", "uraft")
    assert load_registrar(weights).num_iters == 5 and load_registrar(product_checkpoint(stages, tmp_path)).num_iters == 2
    as_trained = export_product(stages[:1] + [Stage("two", ("a=2",), 1.0)], tmp_path, tmp_path / "plain.pt", "uraft")
    assert load_registrar(as_trained).num_iters == 2
    (tmp_path / "bad.yaml").write_text("stages: [{name: one, overrides: [a=1], seconds_per_step: 2.0, test_num_iters: 0}]\n")
    with pytest.raises(ValueError, match=r"bad.yaml: test_num_iters must be a whole number >= 1"):
        load_recipe(tmp_path / "bad.yaml")


def _documented_warm_start_command() -> list[str]:
    """The train.py overrides weights/README.md gives for weights/uraft.pt's last stage."""
    section = (ROOT / "weights" / "README.md").read_text().split("## `uraft.pt`")[1].split("\n## ")[0]
    command = section.split("```bash\n")[1].split("```")[0].replace("\\\n", " ").splitlines()[0]
    return shlex.split(command.split("train.py", 1)[1])


def test_the_warm_recipe_makes_the_shipped_networks_documented_continuation_after_the_fine_tuning(tmp_path):
    warm = load_recipe(recipe_file("uraft_warm", CONFIGS))
    assert [s.name for s in warm] == ["pretraining", "pretraining_fluid", "pretraining_more", "finetuning", "warm_start"]
    configs = stage_configs(CONFIGS, warm, ["model=uraft", "loss=fa_cyclic", "seed=2"], tmp_path)
    finetuning, warm_start = configs[3], configs[4]
    assert finetuning.loss.kind == warm_start.loss.kind == "fa_cyclic"  # the user's loss reaches both
    assert warm_start.model.net.pretrained == str(tmp_path / "finetuning" / "checkpoints" / "best.ckpt")
    documented = compose_config(CONFIGS, "train", _documented_warm_start_command(), tmp_path / "documented")
    assert documented.model.net.pretrained == "weights/uraft_long.pt"  # the export of the fine-tuning's best.ckpt
    for key in ("loss", "data", "model.optimizer", "model.scheduler", "model.net.input_scale", "trainer.max_steps",
                "trainer.val_check_interval", "seed"):
        assert OmegaConf.select(warm_start, key) == OmegaConf.select(documented, key), key
    long = stage_configs(CONFIGS, load_recipe(recipe_file("uraft_long", CONFIGS)), ["loss=fa_cyclic", "seed=2"], tmp_path)
    assert all(OmegaConf.select(mine, k) == OmegaConf.select(theirs, k) for mine, theirs in zip(configs, long)
               for k in ("loss", "data", "trainer.max_steps", "model.net.pretrained"))  # the first four are uraft_long's
    assert warm_start.data.train_pairs.reference_force_n == [2.0, 22.0]  # pairs between any two frames
    assert warm_start.data.known_motion.zoom_max == 2.0 and warm_start.seed == 3 and finetuning.seed == 2
    assert warm_start.model.net.input_scale == 1.5 and warm[-1].test_num_iters == 12
    assert round(sum(estimate_minutes(warm, configs))) == 284  # 201 + 18 (the teacher's 4410 pairs) + 600 steps at 6.5 s
    assert product_checkpoint(warm, tmp_path) == tmp_path / "warm_start" / "checkpoints" / "last.ckpt"
    assert product_checkpoint(URAFT, tmp_path) == tmp_path / "finetuning" / "checkpoints" / "best.ckpt"
