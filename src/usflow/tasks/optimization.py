"""The optimiser (and learning-rate scheduler) of a task from its configured factories (Hydra ``_partial_``)."""

from __future__ import annotations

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
    return {"optimizer": built, "lr_scheduler": scheduler(optimizer=built)}
