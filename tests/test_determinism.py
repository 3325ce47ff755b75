"""Determinism: the data seed alone fixes a generated dataset, byte for byte; the training seed alone fixes a
CPU training run's metrics."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch

from usflow.cli.common import compose_config
from usflow.cli.generate import generate
from usflow.cli.train import train

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY_DATA = ["image_size=64", "dataset.sequence_kwargs.n_frames=3", "n_sequences=3"]


def folder_hash(root: Path) -> str:
    """SHA-256 over every file's relative path and bytes, in path order."""
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


@pytest.mark.parametrize("kind", ["palpation", "scanning"])
def test_the_same_data_seed_writes_a_byte_identical_dataset(kind, tmp_path):
    def dataset(name, *overrides):
        cfg = compose_config(CONFIGS, "generate", [f"dataset={kind}", f"out_dir={tmp_path / name}", *TINY_DATA, *overrides], tmp_path)
        return folder_hash(generate(cfg))

    first = dataset("a", "seed=4")
    assert dataset("b", "seed=4") == first
    assert dataset("c", "seed=5") != first
    assert dataset("d", "seed=4", "workers=2") == first  # worker processes change nothing in the files


def test_the_same_training_seed_gives_identical_cpu_metrics_and_another_seed_does_not(tiny_dataset, tmp_path):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    run = ["model=uraft", "recipe=null", "loss=us", f"data.root={tiny_dataset}", "logger=csv", "data.batch_size=2",
           "model.net.num_iters=2", "trainer.max_steps=3", "+trainer.val_check_interval=3", "test=false",
           "data.train_crop=48", "data.train_swap=0.5"]
    try:
        metrics = [train(compose_config(CONFIGS, "train", [*run, f"seed={seed}"], tmp_path / name))
                   for name, seed in (("a", 1), ("b", 1), ("c", 2))]
    finally:
        torch.set_num_threads(threads)
    assert metrics[0] == metrics[1] and "val/ssim" in metrics[0]
    assert metrics[2]["train/loss"] != metrics[0]["train/loss"]
