"""Registration as a LightningModule: any :class:`~usflow.baselines.base.Registrar`, trained or not.

A net that names ``conditions`` (:class:`~usflow.baselines.base.Registrar`, e.g. the pair's forces) gets those
batch entries as keyword arguments. Training needs a ``loss``: a module called as ``loss(net=net, batch=batch)``
returning a dict of scalar tensors with at least ``"loss"`` (the unsupervised losses of U-RAFT follow this contract).
Validation and test compute :func:`usflow.eval.metrics.registration_metrics` for every pair;
test results per test set are kept in :attr:`RegistrationTask.test_results` for tables.
"""

from __future__ import annotations

import time
from typing import Callable

import lightning as L
import torch
from torch import nn

from usflow.baselines.base import Registrar
from usflow.data.generate import recorded_simulator_version
from usflow.eval.metrics import registration_metrics
from usflow.registration import registrar_record
from usflow.tasks.optimization import run_length_kwargs
from usflow.tasks.test_results import CollectsTestResults


class RegistrationTask(CollectsTestResults, L.LightningModule):
    """``net(deformed, reference, **conditions) → flow`` with metrics, logging and (optional) training."""

    def __init__(
        self,
        net: Registrar,
        *,
        name: str,
        loss: nn.Module | None = None,
        optimizer: Callable | None = None,
        scheduler: Callable | None = None,
    ):
        super().__init__()
        self.net = net
        self.name = name
        self.loss = loss
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.save_hyperparameters("name")

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, **conditions: torch.Tensor) -> torch.Tensor:
        return self.net(deformed, reference, **conditions)

    def register(self, batch: dict) -> torch.Tensor:
        """The flow ``(B, 2, H, W)`` of a batch's pairs, with the batch entries the net's ``conditions`` name."""
        missing = [k for k in self.net.conditions if k not in batch]
        if missing:
            raise ValueError(f"batch: model {self.name!r} ({type(self.net).__name__}) needs {missing[0]!r}, "
                             f"which the batch lacks (it has {', '.join(sorted(batch))})")
        return self(batch["deformed"], batch["reference"], **{k: batch[k] for k in self.net.conditions})

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """Record how to rebuild the network, so :func:`usflow.register` can load it without the config, and the
        simulator version of the phantom data it was trained on (none for real data)."""
        checkpoint["registrar"] = registrar_record(self.net)
        dataset = getattr(self._trainer and self.trainer.datamodule, "dataset", None)
        version = recorded_simulator_version(dataset.info) if dataset is not None else None
        if version is not None:
            checkpoint["simulator_version"] = version

    # ---------------------------------------------------------------------------------- training

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        if self.loss is None:
            raise RuntimeError(f"model {self.name!r}: training needs a loss (set loss=...)")
        terms = self.loss(net=self.net, batch=batch)
        self.log_dict({f"train/{k}": v.detach() for k, v in terms.items()}, prog_bar=True, batch_size=len(batch["deformed"]))
        return terms["loss"]

    def configure_optimizers(self):
        if not self.net.trainable:
            return None
        if self.optimizer_factory is None:
            raise RuntimeError(f"model {self.name!r} has trainable parameters but no optimizer configured")
        optimizer = self.optimizer_factory(params=[p for p in self.parameters() if p.requires_grad])
        if self.scheduler_factory is None:
            return optimizer
        scheduler = self.scheduler_factory(optimizer=optimizer, **run_length_kwargs(self, self.scheduler_factory))
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}

    # -------------------------------------------------------------------------------- evaluation

    def validation_step(self, batch: dict, batch_idx: int) -> dict:
        flow = self.register(batch)
        metrics = registration_metrics(batch, flow)
        self.log_dict(
            {f"val/{k}": _nanmean(v) for k, v in metrics.items()}, prog_bar=True, batch_size=len(flow)
        )
        return {"flow": flow}

    def test_step(self, batch: dict, batch_idx: int, dataloader_idx: int = 0) -> dict:
        start = time.perf_counter()
        flow = self.register(batch)
        elapsed_ms = (time.perf_counter() - start) * 1000.0 / len(flow)
        values = self.test_values(self.test_set_name(dataloader_idx))
        for key, v in registration_metrics(batch, flow).items():
            values[key].extend(v.detach().cpu().tolist())
        values["ms_per_pair"].extend([elapsed_ms] * len(flow))
        values["sequence"].extend(batch["sequence"])
        return {"flow": flow}

    def test_set_name(self, dataloader_idx: int) -> str:
        """Name of a test dataloader: the datamodule's ``test_set_names`` entry, else ``test_<i>``."""
        names = getattr(self.trainer.datamodule, "test_set_names", None) if self._trainer else None
        return names[dataloader_idx] if names else f"test_{dataloader_idx}"


def _nanmean(v: torch.Tensor) -> torch.Tensor:
    finite = v[~torch.isnan(v)]
    return finite.mean() if finite.numel() else torch.tensor(float("nan"))

