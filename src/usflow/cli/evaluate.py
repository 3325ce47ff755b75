"""``python eval.py task=registration``: every configured method on the test pair sets, one table."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig

from usflow.cli.common import build_trainer, log
from usflow.eval.metrics import registration_metrics
from usflow.eval.tables import summarise, write_tables
from usflow.registration import load_registrar, read_checkpoint
from usflow.tasks.registration import RegistrationTask

TASKS = ("registration",)


def evaluate(cfg: DictConfig) -> list[dict]:
    """Test each method of ``cfg.methods`` on ``cfg.data``'s test sets; write ``<task>.md/.csv``; return rows."""
    if cfg.task not in TASKS:
        raise ValueError(f"task={cfg.task!r}: expected one of {', '.join(TASKS)}")
    L.seed_everything(cfg.seed, workers=True)
    out_dir = Path(cfg.paths.output_dir)
    datamodule = instantiate(cfg.data)
    tasks = [instantiate(method_cfg) for method_cfg in cfg.methods.values()]
    tasks += [checkpoint_task(path, num_iters=cfg.get("ckpt_num_iters")) for path in _as_list(cfg.get("ckpt_path"))]
    rows = []
    for task in tasks:
        log.info("evaluating %s", task.name)
        trainer = build_trainer(cfg)
        trainer.test(task, datamodule=datamodule, ckpt_path=None, verbose=False)
        rows += summarise(task.name, task.test_results)
    rows += ground_truth_rows(datamodule)
    md, _ = write_tables(rows, out_dir, cfg.task)
    print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return rows


def ground_truth_rows(datamodule) -> list[dict]:
    """The "ground truth" row: metrics of the true flow itself — the ceiling of SSIM / IoU that
    speckle decorrelation and out-of-plane motion leave (EPE 0 by definition). Empty without flows."""
    results = {}
    for name, loader in zip(datamodule.test_set_names, datamodule.test_dataloader()):
        values = defaultdict(list)
        for batch in loader:
            if "flow" not in batch:
                return []
            for key, v in registration_metrics(batch, batch["flow"]).items():
                values[key].extend(v.tolist())
        results[name] = dict(values)
    return summarise("ground truth", results)


def checkpoint_task(path: str, *, num_iters: int | None = None) -> RegistrationTask:
    """A test-only task around the network of a training checkpoint, named as it was trained
    (``num_iters``: RAFT iterations at test, ``None`` = as trained)."""
    name = read_checkpoint(path).get("hyper_parameters", {}).get("name", Path(path).stem)
    return RegistrationTask(load_registrar(path, num_iters=num_iters), name=name)


def _as_list(value) -> list[str]:
    if value is None:
        return []
    return [str(value)] if isinstance(value, (str, Path)) else [str(v) for v in value]
