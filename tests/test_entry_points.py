"""train.py / eval.py / generate.py configs composed with Hydra's compose API and run end to end."""

from pathlib import Path

import pytest
import torch
from usflow.cli.common import compose_config
from usflow.cli.evaluate import evaluate
from usflow.cli.train import train

CONFIGS = str(Path(__file__).resolve().parents[1] / "configs")


TINY_PAIRS = "data.test_pair_sets.pairs_2N_22N.deformed_force_n=12.0"  # the tiny dataset stops at 12 N


def _compose(name: str, overrides: list[str], out_dir: Path):
    return compose_config(CONFIGS, name, overrides, out_dir)


@pytest.mark.parametrize("name", ["train", "eval", "generate"])
def test_configs_compose_with_defaults(name, tmp_path):
    overrides = ["out_dir=x"] if name == "generate" else []
    cfg = _compose(name, overrides, tmp_path)
    assert cfg.paths.data_dir.endswith("data")
    if name != "generate":
        from hydra.utils import instantiate

        from usflow.sim import SIMULATOR_VERSION

        dm = instantiate(cfg.data)  # names its folders; generates nothing until prepare_data
        assert dm.default_root.name == f"phantom_v{SIMULATOR_VERSION}_palpation_n30_256px_seed0"
        assert dm.fresh_test_root.name == f"phantom_v{SIMULATOR_VERSION}_palpation_fresh_test_n24_256px"
        assert cfg.data.default_dataset.kind == "palpation"


def test_data_seed_changes_the_data_and_the_training_seed_does_not(tmp_path):
    from hydra.utils import instantiate

    def data(*overrides):
        dm = instantiate(_compose("train", list(overrides), tmp_path).data)
        return dm.default_root.name, dm.default_dataset["seed"], dm.fresh_test_root

    base = data()
    assert base[1] == 0 and data("seed=7") == base  # the training seed leaves the data alone
    name, seed, fresh = data("data.seed=3")
    assert name.endswith("_seed3") and seed == 3 and name != base[0]
    assert fresh == base[2]  # one fresh test set for every data seed
    assert data("data=scanning_pairs", "data.seed=3")[0].endswith("scanning_n30_256px_seed3")
    custom = tmp_path / "my_default"
    assert instantiate(_compose("train", [f"data.default_root={custom}"], tmp_path).data).data_root == custom


@pytest.mark.parametrize("data", ["palpation_pairs", "scanning_pairs", "palpation_sequences", "segmentation"])
def test_every_datamodule_config_instantiates(data, tmp_path):
    from hydra.utils import instantiate

    cfg = _compose("train", [f"data={data}"], tmp_path)
    dm = instantiate(cfg.data)
    assert dm.default_dataset["kind"] in ("palpation", "scanning") and dm.root is None


def test_default_phantom_dataset_from_the_composed_config(tmp_path):
    from hydra.utils import instantiate

    from usflow.sim import SIMULATOR_VERSION

    overrides = [
        f"paths.data_dir={tmp_path}", "data.default_dataset.n_sequences=2", "data.default_dataset.image_size=64",
        "data.default_dataset.sequence_kwargs.n_frames=3", "data.fresh_test_locations=2",
    ]
    dm = instantiate(_compose("train", overrides, tmp_path / "out").data)
    dm.setup()
    root = tmp_path / f"phantom_v{SIMULATOR_VERSION}_palpation_n2_64px_seed0"
    fresh = tmp_path / f"phantom_v{SIMULATOR_VERSION}_palpation_fresh_test_n2_64px"
    assert (root / "dataset.json").is_file() and (fresh / "dataset.json").is_file()
    assert len(dm.split_sequences("train")) == 1 and len(dm.split_sequences("val")) == 1
    assert [s.name for s in dm.split_sequences("test")] == ["palpation_fresh_0000", "palpation_fresh_0001"]
    assert dm.dataset.info.generator["sequence_kwargs"]["n_frames"] == 3
    assert dm.test_dataset.info.generator["role"] == "fresh_test"


def test_generate_writes_a_dataset_or_the_fresh_test_set(tmp_path):
    from usflow.cli.generate import generate
    from usflow.data.format import read_dataset

    tiny = ["image_size=64", "dataset.sequence_kwargs.n_frames=3"]
    mine = generate(_compose("generate", [f"out_dir={tmp_path / 'mine'}", "n_sequences=2", "seed=5", *tiny], tmp_path))
    assert sorted(read_dataset(mine).sequences) == ["train", "val"] and read_dataset(mine).info.generator["seed"] == 5
    fresh = generate(_compose("generate", [f"out_dir={tmp_path / 'fresh'}", "fresh_test=true", "n_locations=2", *tiny], tmp_path))
    assert read_dataset(fresh).info.generator["role"] == "fresh_test" and len(read_dataset(fresh).split("test")) == 2


def test_train_farneback_on_a_dataset_writes_table_and_figures(tiny_dataset, tmp_path):
    out = tmp_path / "run"
    cfg = _compose("train", [f"data.root={tiny_dataset}", TINY_PAIRS, "logger=csv", "data.batch_size=2"], out)
    metrics = train(cfg)
    assert metrics["val/ssim"] > 0.5
    table = (out / "results.md").read_text()
    assert "farneback" in table and "pairs_2N_10N" in table and "EPE px" in table
    assert (out / "results.csv").is_file() and (out / "config.yaml").is_file()
    assert sorted(p.name for p in (out / "figures").glob("*.png"))[:1] == ["farneback_pairs_2N_10N_0.png"]
    # the registration beats doing nothing on the exact ground truth
    assert metrics["test/pairs_2N_10N/epe"] < 0.5 * _identity_epe(tiny_dataset)


def _identity_epe(root):
    from usflow.data.datasets import ForcePairDataset, PairSpec
    from usflow.data.format import read_dataset

    item = ForcePairDataset(read_dataset(root).split("test"), PairSpec(2.0, 10.0))[0]
    return float(item["flow"].norm(dim=0).mean())


def test_eval_compares_methods_in_one_table(tiny_dataset, tmp_path):
    """As `make demo` runs it: the baselines, the shipped network alone, run both ways and in a pipeline, and the
    ground truth."""
    out = tmp_path / "eval"
    weights = Path(CONFIGS).parent / "weights"
    shipped = f"ckpt_path=[{weights / 'uraft.pt'},{weights / 'uraft_dis_vr_chain.pt'}]"
    slow = ["~methods.demons_by_epe", "~methods.demons_by_criterion"]  # 200 Demons iterations: the full run's
    cfg = _compose("eval", [f"data.root={tiny_dataset}", TINY_PAIRS, shipped, *slow], out)
    rows = evaluate(cfg)
    by = {(r["method"], r["pair_set"]): r for r in rows}
    tuned = {f"{family}_by_{rule}" for family in ("farneback", "dis", "classical_chain") for rule in ("epe", "criterion")}
    assert set(m for m, _ in by) == {"farneback", "dis", "demons", "identity", "mean_field", *tuned,
                                     "uraft", "uraft_inverse_consistent", "uraft+dis+vr", "ground truth"}
    assert by[("uraft+dis+vr", "pairs_2N_10N")]["epe"] < by[("identity", "pairs_2N_10N")]["epe"]
    assert by[("uraft_inverse_consistent", "pairs_2N_10N")]["epe"] < by[("identity", "pairs_2N_10N")]["epe"]
    assert by[("ground truth", "pairs_2N_10N")]["epe"] == 0.0
    assert 0 < by[("dis", "pairs_2N_10N")]["f_ssim"] <= 1
    assert by[("identity", "pairs_2N_10N")]["folding_pct"] == 0.0
    assert by[("farneback", "pairs_2N_10N")]["epe"] < by[("identity", "pairs_2N_10N")]["epe"]
    assert by[("farneback", "pairs_2N_10N")]["ssim"] > by[("identity", "pairs_2N_10N")]["ssim"]
    assert (out / "registration.md").is_file() and (out / "registration.csv").is_file()
    assert (out / "registration_differences.md").is_file()


def test_eval_runs_the_chosen_rows_only(tiny_dataset, tmp_path):
    rows = evaluate(_compose("eval", [f"data.root={tiny_dataset}", TINY_PAIRS, "rows=[identity,dis_by_epe]"], tmp_path / "ev"))
    assert {r["method"] for r in rows} == {"identity", "dis_by_epe", "ground truth"}
    with pytest.raises(ValueError, match="rows: 'dis_tuned' is not a configured method"):
        evaluate(_compose("eval", [f"data.root={tiny_dataset}", TINY_PAIRS, "rows=[dis_tuned]"], tmp_path / "bad"))
    with pytest.raises(ValueError, match=r"rows=\[\]: no configured method and no ckpt_path"):
        evaluate(_compose("eval", [f"data.root={tiny_dataset}", TINY_PAIRS, "rows=[]"], tmp_path / "none"))


def test_eval_rejects_unknown_task(tmp_path):
    cfg = _compose("eval", ["task=tracking"], tmp_path)
    with pytest.raises(ValueError, match="task='tracking': expected one of registration"):
        evaluate(cfg)


def test_train_uraft_then_eval_and_register_from_its_checkpoint(tiny_dataset, tmp_path):
    import numpy as np

    from usflow import register
    from usflow.data.format import read_dataset
    from usflow.registration import export_weights

    out = tmp_path / "uraft"
    overrides = [
        "model=uraft", "loss=fa_cyclic", f"data.root={tiny_dataset}", TINY_PAIRS, "logger=csv",
        "data.batch_size=2", "model.net.num_iters=2", "trainer.max_epochs=1", "+trainer.limit_train_batches=2",
        "data.feature_radius=4",
    ]
    metrics = train(_compose("train", overrides, out))
    assert np.isfinite(metrics["train/loss"]) and "test/pairs_2N_10N/epe" in metrics
    ckpt = out / "checkpoints" / "last.ckpt"
    assert ckpt.is_file()
    rows = evaluate(_compose("eval", [f"data.root={tiny_dataset}", TINY_PAIRS, f"ckpt_path={ckpt}", "rows=[]"], tmp_path / "ev"))
    assert {r["method"] for r in rows} == {"uraft_fa_cyclic", "ground truth"}  # rows=[]: the checkpoint alone
    seq = read_dataset(tiny_dataset).split("test")[0]
    flow = register(seq.load_image(0), seq.load_image(3), method="uraft", checkpoint=str(ckpt), num_iters=2)
    assert flow.shape == (64, 64, 2) and flow.dtype == np.float32 and np.isfinite(flow).all()
    weights = export_weights(ckpt, tmp_path / "weights" / "uraft.pt")  # the network alone
    assert weights.stat().st_size < 0.5 * ckpt.stat().st_size
    slim = register(seq.load_image(0), seq.load_image(3), method="uraft", checkpoint=str(weights), num_iters=2)
    np.testing.assert_array_equal(slim, flow)
    with pytest.raises(FileExistsError, match="exists"):
        export_weights(ckpt, weights)
    from usflow.registration import read_checkpoint

    assert read_checkpoint(weights)["hyper_parameters"]["name"] == "uraft_fa_cyclic"
    assert read_checkpoint(export_weights(ckpt, tmp_path / "named.pt", name="uraft"))["hyper_parameters"]["name"] == "uraft"
    from usflow.baselines import DISRegistrar
    from usflow.pipeline import Pipeline
    from usflow.registration import load_registrar, save_registrar

    scaled = export_weights(ckpt, tmp_path / "scaled.pt", input_scale=2.0)  # the same network on frames resampled 2×
    assert load_registrar(scaled).input_scale == 2.0 and load_registrar(scaled).num_iters == load_registrar(ckpt).num_iters
    longer = load_registrar(export_weights(ckpt, tmp_path / "longer.pt", input_scale=1.5, num_iters=5))
    assert (longer.input_scale, longer.num_iters) == (1.5, 5)
    assert read_checkpoint(scaled).get("simulator_version") == read_checkpoint(ckpt).get("simulator_version")
    assert register(seq.load_image(0), seq.load_image(3), method="uraft", checkpoint=str(scaled), num_iters=2).shape == (64, 64, 2)
    classical = save_registrar(Pipeline(stages=[DISRegistrar()]), tmp_path / "classical.pt")
    with pytest.raises(ValueError, match=r"input_scale: .*classical.pt holds a Pipeline, not a U-RAFT network alone"):
        export_weights(classical, tmp_path / "x.pt", input_scale=2.0)
    with pytest.raises(ValueError, match=r"num_iters: .*classical.pt holds a Pipeline"):
        export_weights(classical, tmp_path / "y.pt", num_iters=12)


def test_distillation_experiment_trains_with_all_its_terms(tiny_dataset, tmp_path):
    """experiment=uraft_distill: photometric, teacher and known-motion terms, pairs both ways, as configured."""
    import numpy as np

    overrides = [
        "experiment=uraft_distill", f"data.root={tiny_dataset}", TINY_PAIRS, "logger=csv", "data.batch_size=2",
        "data.train_crop=48", "data.train_swap=0.5", "model.net.num_iters=2", "trainer.max_steps=2",
        "trainer.val_check_interval=2", "test=false", "callbacks=none", "loss.mask_out_of_view=true",
    ]
    metrics = train(_compose("train", overrides, tmp_path / "distill"))
    assert all(np.isfinite(metrics[f"train/{k}"]) for k in ("loss", "similarity", "teacher", "known_motion"))
    assert metrics["train/teacher"] > 0 and metrics["train/known_motion"] > 0


def test_pretrain_on_textures_then_finetune_from_its_checkpoint(tiny_dataset, tmp_path):
    """Pre-training on generated textures (experiment=uraft_pretrain), then uraft_finetune from its checkpoint."""
    import numpy as np

    from usflow.registration import load_registrar, read_checkpoint

    tiny = [
        f"data.root={tiny_dataset}", TINY_PAIRS, "logger=csv", "data.batch_size=2", "data.train_crop=48",
        "model.net.num_iters=2", "trainer.max_steps=2", "trainer.val_check_interval=2", "trainer.log_every_n_steps=1",
    ]
    pre = tmp_path / "pretrain"
    metrics = train(_compose("train", ["experiment=uraft_pretrain", "test=false", "data.train_length=8", *tiny], pre))
    assert np.isfinite(metrics["train/epe"]) and "val/epe" in metrics
    ckpt = pre / "checkpoints" / "last.ckpt"
    assert (pre / "checkpoints" / "best.ckpt").is_file() and read_checkpoint(ckpt)["global_step"] == 2
    fine = tmp_path / "finetune"
    with pytest.raises(Exception, match="needs model.net.pretrained="):  # the fine-tuning stage needs its start
        train(_compose("train", ["experiment=uraft_finetune", *tiny], fine))
    metrics = train(_compose("train", ["experiment=uraft_finetune", f"model.net.pretrained={ckpt}", *tiny], fine))
    assert "test/pairs_2N_10N/epe" in metrics and (fine / "results.md").is_file()
    assert "uraft_us_finetuned" in (fine / "results.md").read_text()
    assert load_registrar(fine / "checkpoints" / "last.ckpt").config["num_iters"] == 2


def test_guided_stages_of_make_uraft_chain(tiny_dataset, tmp_path):
    """`make uraft-chain`: U-RAFT from scratch, experiment=uraft_guided from it (a pipeline),
    then experiment=uraft_chain guided by that pipeline."""
    import numpy as np

    from usflow import register
    from usflow.data.format import read_dataset
    from usflow.registration import load_registrar

    tiny = [
        f"data.root={tiny_dataset}", TINY_PAIRS, "logger=csv", "data.batch_size=2", "data.train_crop=48",
        "trainer.max_steps=2", "trainer.val_check_interval=2", "test=false",
    ]
    train(_compose("train", ["experiment=uraft_phantom", "model.net.num_iters=2", *tiny], tmp_path / "us"))
    with pytest.raises(Exception, match="needs guide="):
        train(_compose("train", ["experiment=uraft_guided", *tiny], tmp_path / "guided"))
    guide = tmp_path / "us" / "checkpoints" / "best.ckpt"
    train(_compose("train", ["experiment=uraft_guided", f"guide={guide}", *tiny], tmp_path / "guided"))
    guide2 = tmp_path / "guided" / "checkpoints" / "best.ckpt"
    metrics = train(_compose("train", ["experiment=uraft_chain", f"guide={guide2}", *tiny], tmp_path / "chain"))
    assert np.isfinite(metrics["val/epe"])
    chain_file = tmp_path / "chain" / "checkpoints" / "best.ckpt"
    net = load_registrar(chain_file)
    names = [type(s).__name__ for s in net.stages]
    assert names == ["Pipeline", "FlowSmoothing", "DISRegistrar", "RAFTRegistrar",
                     "VariationalRefinementRegistrar", "VariationalRefinementRegistrar"]
    assert [type(s).__name__ for s in net.stages[0].stages] == ["RAFTRegistrar", "FlowSmoothing", "DISRegistrar", "RAFTRegistrar"]
    assert net.stages[2].config["finest_scale"] == 0 and net.stages[1].config["sigma"] == 8.0
    first = load_registrar(guide)
    for a, b in zip(first.state_dict().values(), net.stages[0].stages[0].state_dict().values()):
        assert torch.equal(a, b)  # the stage-1 weights travel, frozen, inside the final checkpoint
    assert read_name(chain_file) == "uraft+dis+vr"
    seq = read_dataset(tiny_dataset).split("test")[0]
    flow = register(seq.load_image(0), seq.load_image(3), method="pipeline", checkpoint=str(chain_file))
    assert flow.shape == (64, 64, 2) and np.isfinite(flow).all()


def read_name(checkpoint) -> str:
    from usflow.registration import read_checkpoint

    return read_checkpoint(checkpoint)["hyper_parameters"]["name"]


@pytest.mark.parametrize("loss", ["us", "cyclic", "fa_cyclic"])
def test_a_uraft_loss_selects_uraft_unless_a_model_is_given(loss, tmp_path):
    """`python train.py -m loss=us,cyclic,fa_cyclic` sweeps U-RAFT; an explicit model= still wins."""
    cfg = _compose("train", [f"loss={loss}"], tmp_path)
    assert cfg.model.net._target_.endswith("RAFTRegistrar") and cfg.loss.kind == loss
    assert _compose("train", [f"loss={loss}", "model=dis"], tmp_path).model.net._target_.endswith("DISRegistrar")


def test_weights_from_another_phantom_version_are_labelled(tmp_path):
    """The shipped weights predate simulator versions (phantom v1): on v2 data their row says so."""
    from usflow.cli.evaluate import checkpoint_task

    weights = Path(CONFIGS).parent / "weights" / "uraft_dis_vr_chain.pt"
    assert checkpoint_task(str(weights), simulator_version=2).name == "uraft+dis+vr (trained on phantom v1)"
    assert checkpoint_task(str(weights), simulator_version=1).name == "uraft+dis+vr"
    assert checkpoint_task(str(weights)).name == "uraft+dis+vr"  # real data: no version to compare
    seed = checkpoint_task(str(weights), simulator_version=2, name="chain_seed1").name
    assert seed == "chain (trained on phantom v1)_seed1"  # the label goes before the seed: seeds still merge


def test_checkpoints_named_as_seeds_merge_into_one_row(tiny_dataset, tmp_path):
    """ckpt_names: one name per checkpoint; `<name>_seed<k>` rows become one row with the mean and std over seeds."""
    weights = Path(CONFIGS).parent / "weights" / "uraft.pt"
    two = [f"data.root={tiny_dataset}", TINY_PAIRS, "rows=[identity]", f"ckpt_path=[{weights},{weights}]"]
    rows = evaluate(_compose("eval", [*two, "ckpt_names=[net_seed1,net_seed2]"], tmp_path / "ev"))
    merged = {r["method"]: r for r in rows if r["pair_set"] == "pairs_2N_10N"}
    assert set(merged) == {"identity", "net", "ground truth"}
    assert merged["net"]["n_seeds"] == 2 and merged["net"]["epe_std"] == 0.0  # one network twice
    assert 0 < merged["net"]["epe"] < merged["identity"]["epe"]
    with pytest.raises(ValueError, match=r"ckpt_names: expected one name per ckpt_path \(2\), got 1"):
        evaluate(_compose("eval", [*two, "ckpt_names=[net_seed1]"], tmp_path / "bad"))


@pytest.mark.parametrize("steps", [0, -2, 1.5])
def test_a_run_of_no_steps_is_a_one_line_error(steps, tmp_path):
    from usflow.cli.common import build_trainer

    cfg = _compose("train", ["model=dis", f"trainer.max_steps={steps}"], tmp_path)
    with pytest.raises(ValueError, match=rf"trainer.max_steps={steps}: expected a number of steps >= 1, or -1"):
        build_trainer(cfg)
    for fine in (-1, 1):
        cfg.trainer.max_steps = fine
        assert build_trainer(cfg).max_steps == fine
