"""``trainer=ddp`` on two CPU processes (gloo): each process trains on its own share of the data, and the two end
with identical weights; a SIGTERM to one process stops both after the same step, with one checkpoint."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _train_on_two_processes(tiny_dataset, tmp_path, *overrides: str) -> subprocess.CompletedProcess:
    command = [sys.executable, str(ROOT / "train.py"), "model=uraft", "recipe=null", "loss=us", f"data.root={tiny_dataset}",
               "data.test_pair_sets.pairs_2N_22N.deformed_force_n=12.0", "trainer=ddp", "trainer.accelerator=cpu",
               "trainer.devices=2", "data.batch_size=2", "model.net.num_iters=2", "data.train_crop=48", "logger=csv",
               f"paths.log_dir={tmp_path / 'outputs'}", "+callbacks.probe._target_=tests.ddp_probe.Probe",
               f"+callbacks.probe.out_dir={tmp_path / 'probe'}", *overrides]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "USFLOW_ROOT": str(ROOT), "PYTHONPATH": str(ROOT)}
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=600, cwd=ROOT)


def test_two_cpu_processes_see_different_data_and_end_with_identical_weights(tiny_dataset, tmp_path):
    probe = tmp_path / "probe"
    done = _train_on_two_processes(tiny_dataset, tmp_path, "trainer.max_steps=2", "+trainer.val_check_interval=2")
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    ranks = [json.loads((probe / f"rank{r}.json").read_text()) for r in (0, 1)]
    assert [r["world"] for r in ranks] == [2, 2] and [r["steps"] for r in ranks] == [2, 2]
    assert len(ranks[0]["items"]) == len(ranks[1]["items"]) == 4  # 2 steps × batch 2 on each process
    assert not set(ranks[0]["items"]) & set(ranks[1]["items"])  # each its own share of the epoch
    assert ranks[0]["weights"] == ranks[1]["weights"]  # gradients all-reduced: one model
    (run,) = (tmp_path / "outputs" / "train" / "runs").iterdir()
    assert (run / "results.md").is_file() and (run / "checkpoints" / "last.ckpt").is_file()


def test_a_sigterm_to_one_process_stops_both_after_the_same_step_with_one_checkpoint(tiny_dataset, tmp_path):
    """Process 1 alone is signalled during step 1 (the second): both finish it, save once and stop with 128 + 15."""
    import torch

    done = _train_on_two_processes(tiny_dataset, tmp_path, "trainer.max_steps=20", "+trainer.val_check_interval=3",
                                   "test=false", "+callbacks.probe.signal_rank=1", "+callbacks.probe.signal_at_step=1")
    assert done.returncode == 128 + signal.SIGTERM, (done.stdout + done.stderr)[-3000:]
    (run,) = (tmp_path / "outputs" / "train" / "runs").iterdir()
    checkpoint = torch.load(run / "checkpoints" / "last.ckpt", weights_only=False, map_location="cpu")
    assert checkpoint["global_step"] == 2  # after the step the signal came in, not at the end of the run
    assert "ckpt_path=" in done.stdout + done.stderr  # the resume command
