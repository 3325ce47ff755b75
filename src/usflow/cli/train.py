"""``python train.py``: fit a model on a dataset, test it, write the results table and figures."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from usflow.cli.common import build_trainer, log
from usflow.eval.tables import REGISTRATION_COLUMNS, summarise, write_tables


def train(cfg: DictConfig) -> dict[str, float]:
    """Run the job ``cfg`` describes; return the logged metrics (validation and test) as floats."""
    L.seed_everything(cfg.seed, workers=True)
    out_dir = Path(cfg.paths.output_dir)
    datamodule = instantiate(cfg.data)
    task = instantiate(cfg.model)
    trainer = build_trainer(cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, out_dir / "config.yaml", resolve=True)

    trained = False
    if cfg.get("train"):
        if any(p.requires_grad for p in task.parameters()):
            trainer.fit(task, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
            trained = True
        else:
            log.info("model %r has no trainable parameters: skipping fit, validating only", task.name)
            trainer.validate(task, datamodule=datamodule)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}

    if cfg.get("test"):
        best = getattr(trainer.checkpoint_callback, "best_model_path", "") if trained else ""
        trainer.test(task, datamodule=datamodule, ckpt_path=best or None, verbose=False)
        metrics.update({k: float(v) for k, v in trainer.callback_metrics.items()})
        md, csv = write_tables(summarise(task.name, task.test_results), out_dir, "results",
                               columns=getattr(task, "table_columns", REGISTRATION_COLUMNS))
        log.info("results table: %s (and %s)", md, csv.name)
        print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return metrics
