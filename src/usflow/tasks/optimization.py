"""The optimiser (and learning-rate scheduler) of a task from its configured factories (Hydra ``_partial_``)."""

from __future__ import annotations

import inspect
from typing import Callable

import lightning as L


def optimizers_from_factories(task: L.LightningModule, optimizer: Callable | None, scheduler: Callable | None):
    """What ``configure_optimizers`` returns: ``optimizer(params=...)`` over all of ``task``'s parameters, with
    ``scheduler(optimizer=...)`` when given; a one-line error naming the task when no optimizer is configured."""
    if optimizer is None:
        raise RuntimeError(f"model {task.name!r}: training needs an optimizer (model.optimizer)")
    built = optimizer(params=task.parameters())
    if scheduler is None:
        return built
    return {"optimizer": built, "lr_scheduler": scheduler(optimizer=built, **run_length_kwargs(task, scheduler))}


def run_length_kwargs(task: L.LightningModule, scheduler: Callable) -> dict:
    """What a scheduler factory needs to know of the run and was not configured with: a ``total_steps`` (OneCycleLR)
    is the trainer's estimated steps, and a warm-up (``pct_start``) that would end at step 0 (e.g. 5 % of a
    20-step run, where torch divides by zero) covers the first two steps instead (at most half the run)."""
    given = getattr(scheduler, "keywords", {})
    if "total_steps" not in inspect.signature(scheduler).parameters or given.get("total_steps") is not None:
        return {}
    total = int(task.trainer.estimated_stepping_batches)
    pct_start = given.get("pct_start")
    if pct_start is None or total < 2 or float(pct_start * total) - 1 != 0:
        return {"total_steps": total}
    return {"total_steps": total, "pct_start": min(0.5, 2.0 / total)}
