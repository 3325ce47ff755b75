"""A ``train.py -m`` sweep ends with its jobs by ``optimized_metric``, best first, and the best setting printed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from usflow.cli.sweep_summary import summary_table

ROOT = Path(__file__).resolve().parents[1]


def test_the_table_puts_the_best_first_by_the_metrics_direction_and_failed_jobs_last():
    records = [{"job": 0, "overrides": ["a=1"], "metric": "val/epe", "mode": "min", "value": 2.0},
               {"job": 1, "overrides": ["a=2"], "metric": "val/epe", "mode": "min", "value": None},
               {"job": 2, "overrides": ["a=3"], "metric": "val/epe", "mode": "min", "value": 1.5}]
    text, best = summary_table(records)
    assert best["job"] == 2
    assert text.splitlines()[2:] == ["| 2 | 1.5 | a=3 |", "| 0 | 2 | a=1 |", "| 1 | failed | a=2 |"]
    assert summary_table([{**r, "mode": "max"} for r in records])[1]["job"] == 0


def test_the_farneback_grid_sweep_writes_its_summary_and_prints_the_best(tiny_dataset, tmp_path):
    logs = tmp_path / "outputs"
    command = [sys.executable, str(ROOT / "train.py"), "-m", "hparams_search=farneback_grid", f"data.root={tiny_dataset}",
               f"paths.log_dir={logs}", "logger=csv", "test=false", "callbacks=none", "model.net.winsize=11,31"]  # replaces the grid's 3 windows: 2 × 2 jobs
    done = subprocess.run(command, env={**os.environ, "USFLOW_ROOT": str(ROOT), "OMP_NUM_THREADS": "1"},
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    (summary,) = logs.glob("train/multiruns/*/sweep_summary.md")
    rows = summary.read_text().splitlines()[2:]
    assert len(rows) == 4 and all("model.net.winsize=" in r and "model.net.poly_n=" in r for r in rows)
    values = [float(r.split("|")[2]) for r in rows]
    assert values == sorted(values, reverse=True) and len(set(values)) > 1  # every setting changes the result
    assert "sweep: best val/ssim" in done.stdout + done.stderr


def test_the_optuna_search_optimises_the_validation_score_train_returns(tiny_dataset, tmp_path):
    logs = tmp_path / "outputs"
    command = [sys.executable, str(ROOT / "train.py"), "-m", "experiment=uraft_phantom", "hparams_search=uraft_optuna",
               "hydra.sweeper.n_trials=2", f"data.root={tiny_dataset}", f"paths.log_dir={logs}", "logger=csv", "test=false", "callbacks=none",
               "trainer.max_steps=2", "trainer.val_check_interval=2", "model.net.num_iters=2", "data.train_crop=48",
               "data.batch_size=2"]
    done = subprocess.run(command, env={**os.environ, "USFLOW_ROOT": str(ROOT), "OMP_NUM_THREADS": "1"},
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    (sweep,) = logs.glob("uraft_phantom/multiruns/*")
    optuna = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(optuna["best_params"]) == {"model.scheduler.max_lr", "loss.beta"}
    rows = (sweep / "sweep_summary.md").read_text().splitlines()[2:]
    assert len(rows) == 2 and all("loss.beta=" in r for r in rows)
    assert float(rows[0].split("|")[2]) == pytest.approx(optuna["best_value"], abs=1e-3)  # the same best trial
