"""bench/gpu_uraft.py's CPU smoke run: the whole schedule (texture pre-training, two seeds), resumed, then the table."""

import pytest

from .conftest import bench_script
from .test_entry_points import TINY_PAIRS



@pytest.fixture
def schedule(monkeypatch):
    return bench_script("gpu_uraft", monkeypatch)


def test_smoke_schedule_trains_each_seed_and_writes_one_table(schedule, tiny_dataset, tmp_path):
    out = tmp_path / "run"
    data = [f"data.root={tiny_dataset}", TINY_PAIRS]
    argv = ["--out", str(out), "--cpu", "--seeds", "1", "2", "--steps", "2", "--pretrain-steps", "2", "--batch", "2", "--crop", "48",
            "--methods", "identity", "--train", *data, "model.net.num_iters=2", "--eval", *data]
    schedule(*argv)
    for seed in (1, 2):
        assert (out / f"us_seed{seed}" / "checkpoints" / "last.ckpt").is_file()
        assert (out / f"pretrain_seed{seed}" / "checkpoints" / "last.ckpt").is_file()
    table = (out / "eval" / "registration.md").read_text()
    assert "uraft_us (2 seeds)" in table and "| identity |" in table and "dis" not in table
    assert "| us_seed2 | 2 |" in (out / "schedule.md").read_text() and "| pretrain_seed1 | 2 |" in (out / "schedule.md").read_text()
    from argparse import Namespace

    args = Namespace(cpu=True, steps=4, batch=2, crop=48, train=[], precision="bf16-mixed", finetune_lr=1e-4)
    start = out / "pretrain_seed1" / "checkpoints" / "last.ckpt"
    finetuned = schedule.module.train_overrides(args, "us", 3, out / "us_seed3", start)
    assert f"model.net.pretrained={start}" in finetuned and "model.optimizer.lr=0.0001" in finetuned
    resumed = schedule.module.train_overrides(args, "us", 1, out / "us_seed1")
    assert f"ckpt_path={out / 'us_seed1' / 'checkpoints' / 'last.ckpt'}" in resumed  # runs resume, never restart
    assert not any(o.startswith("ckpt_path") for o in schedule.module.train_overrides(args, "us", 3, out / "us_seed3"))
