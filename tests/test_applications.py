"""eval.py task=respiratory and task=needle end to end on tiny simulated video datasets."""

from pathlib import Path

import numpy as np
import pytest
import torch

from usflow.cli.common import compose_config
from usflow.cli.evaluate import evaluate
from usflow.data.format import DatasetFormatError
from usflow.data.generate import generate_fresh_test_set

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _eval(overrides, out_dir):
    return evaluate(compose_config(CONFIGS, "eval", overrides, out_dir))


@pytest.fixture(scope="module")
def respiratory_set(tmp_path_factory):
    """Two 128 px lung clips of 20 s at 2 frames/s (the 60 s minimum lowered for the test)."""
    return generate_fresh_test_set(tmp_path_factory.mktemp("resp") / "set", kind="respiratory", n_locations=2, image_size=128,
                                   sequence_kwargs={"n_frames": 40, "frame_rate_hz": 2.0, "min_duration_s": 10.0,
                                                    "view": "lung"}, progress=False)


@pytest.fixture(scope="module")
def needle_set(tmp_path_factory):
    return generate_fresh_test_set(tmp_path_factory.mktemp("needle") / "set", kind="needle", n_locations=2, image_size=64,
                                   sequence_kwargs={"n_frames": 12}, progress=False)


def test_respiratory_table_figures_and_video(respiratory_set, tmp_path):
    out = tmp_path / "resp"
    rows = _eval(["task=respiratory", f"video.root={respiratory_set}", "video.rows=[identity,dis]"], out)
    by = {(r["method"], r["pair_set"]): r for r in rows}
    assert {m for m, _ in by} == {"identity", "dis"} and ("dis", "all sequences") in by
    for seq in ("respiratory_fresh_0000", "respiratory_fresh_0001"):
        ident, dis = by[("identity", seq)], by[("dis", seq)]
        assert ident["after_gt_px"] == pytest.approx(ident["before_gt_px"])  # no registration, no compensation
        assert dis["after_gt_px"] < ident["after_gt_px"] and dis["rate_true_bpm"] > 0 and "rate_error_bpm" in dis
        assert (out / f"respiratory_{seq}.png").is_file()
    assert (out / "respiratory_respiratory_fresh_0000_dis.mp4").stat().st_size > 0
    assert (out / "respiratory_respiratory_fresh_0000_dis_strip.png").is_file()
    assert "rate error /min" in (out / "respiratory.md").read_text()


def test_needle_table_with_warm_start_rows_and_curvature_groups(needle_set, tmp_path):
    from usflow.models.raft import RAFTRegistrar

    from .conftest import save_registrar

    net = save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "net.pt")
    rows = _eval(["task=needle", f"video.root={needle_set}", "video.rows=[identity,farneback]", f"ckpt_path={net}"],
                 tmp_path / "needle")
    by = {(r["method"], r["pair_set"]): r for r in rows}
    names = {m for m, _ in by}
    assert {"identity", "farneback"} <= names and any(n.endswith("+ previous flow") for n in names)
    assert any(n.endswith("+ zero flow") for n in names)
    ident = by[("identity", "all")]
    assert ident["nte_px"] == pytest.approx(ident["nte_unregistered_px"]) and ident["n_pairs"] == 2 * (12 - 5)
    assert len({s for _, s in by}) >= 2  # "all" and the curvature class(es) of the two insertions


def test_video_tasks_refuse_a_dataset_of_another_kind(needle_set, tmp_path):
    with pytest.raises(DatasetFormatError, match=r"dataset\.json: kind is 'needle'; task=respiratory needs a respiratory dataset"):
        _eval(["task=respiratory", f"video.root={needle_set}", "video.rows=[identity]"], tmp_path / "x")


def test_uraft_fine_tunes_on_needle_pairs_by_frame_gap(tmp_path):
    from usflow.cli.train import train
    from usflow.data.datasets import ForcePairDataset, PairSpec
    from usflow.data.format import read_dataset
    from usflow.data.generate import generate_dataset

    root = generate_dataset(tmp_path / "needles", kind="needle", n_sequences=4, image_size=64,
                            sequence_kwargs={"n_frames": 8}, progress=False)
    pairs = ForcePairDataset(read_dataset(root).split("train"), PairSpec(frame_gap=5))
    assert pairs.pairs[:3] == [(0, 5, 0), (0, 6, 1), (0, 7, 2)]  # (sequence, reference = t + 5, deformed = t)
    assert torch.isnan(pairs[0]["force_reference"]) and pairs[0]["flow"].shape == (2, 64, 64)
    overrides = ["experiment=uraft_needle", f"data.root={root}", "data.test_root=null", "trainer.max_steps=2",
                 "trainer.val_check_interval=1", "test=false", "data.batch_size=2", "data.train_crop=64",
                 "model.net.num_iters=1", "logger=csv", "data.train_fraction=0.5"]
    cfg = compose_config(CONFIGS, "train", overrides, tmp_path / "ft")
    assert cfg.model.net.pretrained.endswith("weights/uraft.pt") and cfg.data.train_pairs.frame_gap == 5
    metrics = train(cfg)
    assert np.isfinite(metrics["val/ssim"])
    from usflow.data.datamodules import RegistrationDataModule

    assert len(RegistrationDataModule(str(root), train_fraction=0.1).split_sequences("train")) == 1  # at least one
    with pytest.raises(ValueError, match=r"train_fraction: expected a fraction in \(0, 1\], got 0"):
        RegistrationDataModule(str(root), train_fraction=0)


def test_respiratory_restart_when_worse_reaches_the_tracker(respiratory_set, tmp_path, monkeypatch):
    import usflow.cli.applications as applications

    calls, register = [], applications.register_sequence
    monkeypatch.setattr(applications, "register_sequence", lambda *a, **k: calls.append(k) or register(*a, **k))
    _eval(["task=respiratory", f"video.root={respiratory_set}", "video.rows=[dis]", "respiratory.restart_when_worse=true",
           "respiratory.write_video=false"], tmp_path / "resp")
    assert calls and all(k["warm_start"] and k["restart_when_worse"] for k in calls)
