"""``python train.py``: fit a model on a dataset, test it, write the results table and figures."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from usflow.cli.common import build_trainer, log
from usflow.cli.run_folders import require_unused, resume_checkpoint
from usflow.eval.tables import REGISTRATION_COLUMNS, summarise, write_tables
from usflow.tasks.checkpointing import check_training_checkpoint


def train(cfg: DictConfig) -> dict[str, float]:
    """Run the job ``cfg`` describes; return the logged metrics (validation and test) as floats.

    ``cfg.ckpt_path`` (``last`` or a ``.ckpt``) resumes a run: in its own folder, it continues exactly where the
    checkpoint left it (:mod:`usflow.tasks.checkpointing`)."""
    L.seed_everything(cfg.seed, workers=True)
    out_dir = Path(cfg.paths.output_dir)
    checkpoint = resume_checkpoint(cfg.get("ckpt_path"), out_dir)
    require_unused(out_dir, checkpoint)
    datamodule = instantiate(cfg.data)
    task = instantiate(cfg.model)
    if checkpoint is not None:
        check_training_checkpoint(checkpoint, task, argument="ckpt_path")
    trainer = build_trainer(cfg)
    lead = trainer.is_global_zero  # one process of a data-parallel run writes the files and speaks
    trainable = any(p.requires_grad for p in task.parameters())
    if lead:
        out_dir.mkdir(parents=True, exist_ok=True)
        _save_config(cfg, out_dir / "config.yaml")
        steps = f"{trainer.max_steps} steps" if trainer.max_steps > 0 else f"{trainer.max_epochs} epochs"
        plan = (f"training for {steps}" if trainable and cfg.get("train") else "no training") + \
            (f", resumed from {checkpoint}" if checkpoint else "")
        print(f"{task.name}: {plan}; outputs in {out_dir}")

    trained = False
    if cfg.get("train"):
        if trainable:
            trainer.fit(task, datamodule=datamodule, ckpt_path=checkpoint)
            trained = True
        else:
            log.info("model %r has no trainable parameters: skipping fit, validating only", task.name)
            trainer.validate(task, datamodule=datamodule)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}

    if cfg.get("test"):
        best = getattr(trainer.checkpoint_callback, "best_model_path", "") if trained else ""
        trainer.test(task, datamodule=datamodule, ckpt_path=best or None, verbose=False)
        metrics.update({k: float(v) for k, v in trainer.callback_metrics.items()})
        if lead:
            md, csv = write_tables(summarise(task.name, task.test_results), out_dir, "results",
                                   columns=getattr(task, "table_columns", REGISTRATION_COLUMNS))
            log.info("results table: %s (and %s)", md, csv.name)
            print(md.read_text())
    if lead:
        print(f"outputs written to: {out_dir}")
    return metrics


def _save_config(cfg: DictConfig, path: Path) -> None:
    """The job's resolved config; a resumed run keeps the one it started with and logs what differs."""
    resolved = OmegaConf.to_container(cfg, resolve=True)
    if not path.is_file():
        OmegaConf.save(resolved, path)
        return
    now, first = _flat(resolved), _flat(OmegaConf.to_container(OmegaConf.load(path)))
    changed = sorted(k for k in now.keys() | first.keys() if now.get(k) != first.get(k) and k != "ckpt_path")
    if changed:
        log.warning("resumed with settings other than the run's %s: %s", path.name, ", ".join(changed[:8]))


def _flat(tree, prefix: str = "") -> dict:
    """A nested config as ``{"a.b.c": value}``."""
    if not isinstance(tree, dict) or not tree:
        return {prefix: tree}
    flat = {}
    for key, sub in tree.items():
        flat.update(_flat(sub, f"{prefix}.{key}" if prefix else str(key)))
    return flat
