"""``python eval.py task=registration``: every configured method on the test pair sets, one table."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig

from usflow.cli.common import build_trainer, log
from usflow.eval.tables import summarise, write_tables

TASKS = ("registration",)


def evaluate(cfg: DictConfig) -> list[dict]:
    """Test each method of ``cfg.methods`` on ``cfg.data``'s test sets; write ``<task>.md/.csv``; return rows."""
    if cfg.task not in TASKS:
        raise ValueError(f"task={cfg.task!r}: expected one of {', '.join(TASKS)}")
    L.seed_everything(cfg.seed, workers=True)
    out_dir = Path(cfg.paths.output_dir)
    datamodule = instantiate(cfg.data)
    rows = []
    for key, method_cfg in cfg.methods.items():
        task = instantiate(method_cfg)
        log.info("evaluating %s", key)
        trainer = build_trainer(cfg)
        trainer.test(task, datamodule=datamodule, ckpt_path=None, verbose=False)
        rows += summarise(task.name, task.test_results)
    md, _ = write_tables(rows, out_dir, cfg.task)
    print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return rows
