"""Phy-UGen's training as a LightningModule (thesis Section 5.2.1): force-ordered rollouts with teacher forcing,
the losses of Eqs 5.2–5.5 and PhyDNet's moment loss; validation generates every frame of each validation location
from its 2 N / 10 N pair, as the evaluation does.

Teacher forcing: at each step of a training rollout the true frame is the next input with probability
``max(0, teacher_forcing − teacher_forcing_decay · epoch)``, else the model's own prediction (PhyDNet decays it
linearly with the epoch). Validation metrics need no ground-truth flow (SSIM and PSNR against the real images at
the same forces), so the checkpoint choice exists on real data too; ``val/ssim_extrapolation`` is the mean over
forces above the pair's deformed force (10–22 N).
"""

from __future__ import annotations

from typing import Callable

import lightning as L
import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger

from usflow.data.synthesis import location_pair
from usflow.eval.synthesis import SYNTHESIS_COLUMNS, synthesis_metrics
from usflow.losses.synthesis import SynthesisLoss
from usflow.models.phydnet import moment_loss
from usflow.models.phyugen import PhyUGen
from usflow.registration import class_target
from usflow.synthesis.variable_stiffness import VariableStiffness
from usflow.tasks.optimization import optimizers_from_factories
from usflow.tasks.test_results import CollectsTestResults

__all__ = ["SynthesisTask"]


class SynthesisTask(CollectsTestResults, L.LightningModule):
    """Trains ``net`` (a :class:`~usflow.models.phyugen.PhyUGen`) on batches of
    :class:`~usflow.data.synthesis.RegisteredWindows`; validates and tests on
    :class:`~usflow.data.synthesis.SynthesisLocations` items (one location per batch).

    ``moment_weight``: weight of PhyDNet's moment loss (the mean over the net's PhyCells); ``max_step_n``: the
    largest force step of a generation rollout (:class:`~usflow.synthesis.variable_stiffness.VariableStiffness`).
    """

    table_columns = SYNTHESIS_COLUMNS

    def __init__(self, net: PhyUGen, *, name: str = "phyugen", loss: SynthesisLoss | None = None,
                 moment_weight: float = 1.0, teacher_forcing: float = 1.0, teacher_forcing_decay: float = 0.01,
                 max_step_n: float = 1.0, optimizer: Callable | None = None, scheduler: Callable | None = None):
        super().__init__()
        if not 0.0 <= teacher_forcing <= 1.0 or teacher_forcing_decay < 0:
            raise ValueError(f"teacher_forcing: expected a ratio in [0, 1] and a decay >= 0, got {teacher_forcing} "
                             f"and {teacher_forcing_decay}")
        self.net = net
        self.name = name
        self.loss = loss or SynthesisLoss()
        self.moment_weight = float(moment_weight)
        self.teacher_forcing = float(teacher_forcing)
        self.teacher_forcing_decay = float(teacher_forcing_decay)
        self.max_step_n = float(max_step_n)
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.save_hyperparameters("name", "moment_weight", "teacher_forcing", "teacher_forcing_decay", "max_step_n")

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """Record how to rebuild the network and its rollout step, for
        :func:`~usflow.synthesis.variable_stiffness.load_variable_stiffness` (no config needed)."""
        checkpoint["generator"] = {"target": class_target(type(self.net)), "kwargs": self.net.config,
                                   "max_step_n": self.max_step_n}

    # ---------------------------------------------------------------------------------- training

    def teacher_forcing_ratio(self) -> float:
        """The probability that a training step's input is the true frame, at the current epoch."""
        return max(0.0, self.teacher_forcing - self.teacher_forcing_decay * self.current_epoch)

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        images, flows, forces = batch["images"], batch["flows"], batch["forces"]
        observed = torch.rand(images.shape[1], device=images.device) < self.teacher_forcing_ratio()
        observed[0] = True
        out = self.net.rollout(images=images, flows=flows, forces=forces, observed=observed)
        terms = self.loss(images[:, 1:], flows[:, 1:], out.images, out.warped, out.flows)
        terms["moment"] = torch.stack([moment_loss(cell) for cell in self.net.physics_cells()]).mean()
        terms["loss"] = terms["loss"] + self.moment_weight * terms["moment"]
        self.log_dict({f"train/{k}": v.detach() for k, v in terms.items() if k in ("loss", "image", "flow", "moment")},
                      prog_bar=True, batch_size=len(images))
        self.log("train/teacher_forcing", self.teacher_forcing_ratio(), batch_size=len(images))
        return terms["loss"]

    def configure_optimizers(self):
        return optimizers_from_factories(self, self.optimizer_factory, self.scheduler_factory)

    # -------------------------------------------------------------------------------- evaluation

    def generate(self, item: dict):
        """Every frame of a location item generated from its 2 N / 10 N pair → (Synthesis, metrics per frame)."""
        synthesis = VariableStiffness(self.net, max_step_n=self.max_step_n).generate(location_pair(item), item["forces"])
        return synthesis, synthesis_metrics(synthesis, item["images"], item.get("masks"))

    def validation_step(self, item: dict, batch_idx: int) -> None:
        synthesis, metrics = self.generate(item)
        beyond = item["forces"] > item["forces"][item["deformed_index"]]
        logs = {f"val/{k}": v.nanmean() for k, v in metrics.items()}
        if beyond.any():
            logs["val/ssim_extrapolation"] = metrics["ssim"][beyond].mean()
        self.log_dict(logs, prog_bar=True, batch_size=1)
        if batch_idx == 0 and not self.trainer.sanity_checking:
            self._log_panel(item, synthesis)

    def test_step(self, item: dict, batch_idx: int) -> None:
        _, metrics = self.generate(item)
        beyond = (item["forces"] > item["forces"][item["deformed_index"]]).tolist()
        for k, band in enumerate(beyond):
            values = self.test_values("beyond the pair" if band else "up to the pair")
            for key, v in metrics.items():
                values[key].append(float(v[k]))
            values["sequence"].append(item["sequence"])

    def _log_panel(self, item: dict, synthesis) -> None:
        """TensorBoard: the validation location's real frames (top) over the generated ones (bottom)."""
        tb = next((lg for lg in self.trainer.loggers if isinstance(lg, TensorBoardLogger)), None)
        if tb is None:
            return
        picks = np.linspace(0, len(item["forces"]) - 1, min(6, len(item["forces"]))).round().astype(int)
        real = torch.cat(list(item["images"][picks]), dim=-1)
        fake = torch.cat(list(synthesis.images[picks].to(real.device)), dim=-1)
        tb.experiment.add_image("val/real_over_generated", torch.cat([real, fake], dim=-2).clamp(0, 1),
                                global_step=self.global_step)
