"""Vessel segmentation as a LightningModule (thesis Section 5.3.2): a U-Net trained by Dice + cross-entropy on
:class:`~usflow.data.datasets.SegmentationDataset` batches, chosen and reported by vessel IoU.

Validation logs ``val/vessel_iou`` (the checkpoint metric: the IoU of the vessel pixels, which exists for real
labelled data too), ``val/dice``, ``val/loss`` and, for a net that tells veins from arteries, ``val/iou_vein`` and
``val/iou_artery`` (:mod:`usflow.eval.segmentation`). The test reports every image in the set ``"all"`` and in its
force bin (:func:`~usflow.eval.segmentation.force_bin`, e.g. ``"8–12 N"``), with its force and sequence name.
"""

from __future__ import annotations

from typing import Callable

import lightning as L
import torch
from lightning.pytorch.loggers import TensorBoardLogger

from usflow.eval.segmentation import SEGMENTATION_COLUMNS, force_bin, segmentation_metrics
from usflow.eval.segmentation_figures import label_overlay
from usflow.losses.segmentation import SegmentationLoss
from usflow.models.unet import VesselSegmenter
from usflow.registration import class_target
from usflow.tasks.optimization import optimizers_from_factories
from usflow.tasks.test_results import CollectsTestResults

__all__ = ["SegmentationTask"]

PANEL_IMAGES = 4  # validation images in the TensorBoard panel


class SegmentationTask(CollectsTestResults, L.LightningModule):
    """Trains ``net`` (a :class:`~usflow.models.unet.VesselSegmenter`) on batches of ``image`` ``(B, 1, H, W)``,
    ``mask`` ``(B, H, W)`` (dataset labels), ``force`` ``(B,)`` and ``sequence`` (names); ``loss`` defaults to
    :class:`~usflow.losses.segmentation.SegmentationLoss`."""

    table_columns = SEGMENTATION_COLUMNS

    def __init__(self, net: VesselSegmenter, *, name: str = "unet", loss: SegmentationLoss | None = None,
                 optimizer: Callable | None = None, scheduler: Callable | None = None):
        super().__init__()
        if not isinstance(net, VesselSegmenter):
            raise ValueError(f"net: expected a VesselSegmenter, got {type(net).__name__}")
        self.net = net
        self.name = name
        self.loss = loss or SegmentationLoss()
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.save_hyperparameters("name")

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """Record how to rebuild the network without the config, and the image height it is trained at
        (the datamodule's ``image_size``; ``usflow.segment`` resamples to it)."""
        datamodule = getattr(self.trainer, "datamodule", None) if self._trainer is not None else None
        checkpoint["segmenter"] = {"target": class_target(type(self.net)), "kwargs": self.net.config,
                                   "image_size": getattr(datamodule, "image_size", None)}

    # ---------------------------------------------------------------------------------- training

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        terms = self.loss(self.net(batch["image"]), self.net.targets(batch["mask"]))
        self.log_dict({f"train/{k}": v.detach() for k, v in terms.items()}, prog_bar=True,
                      batch_size=len(batch["image"]))
        return terms["loss"]

    def configure_optimizers(self):
        return optimizers_from_factories(self, self.optimizer_factory, self.scheduler_factory)

    # -------------------------------------------------------------------------------- evaluation

    def evaluate_batch(self, batch: dict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The batch's predicted labels ``(B, H, W)`` (the dataset's convention, also the net's class indices) and
        :func:`~usflow.eval.segmentation.segmentation_metrics` per image, with the batch's ``loss``."""
        logits = self.net(batch["image"])
        pred = logits.argmax(dim=1)
        values = segmentation_metrics(pred, batch["mask"], per_class=self.net.mode == "classes")
        values["loss"] = self.loss(logits, self.net.targets(batch["mask"]))["loss"]
        return pred, values

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        pred, values = self.evaluate_batch(batch)
        logged = ("vessel_iou", "dice", "loss", "iou_vein", "iou_artery")
        self.log_dict({f"val/{k}": v.mean() for k, v in values.items() if k in logged}, prog_bar=True,
                      batch_size=len(pred))
        if batch_idx == 0 and not self.trainer.sanity_checking:
            self._log_panel(batch, pred)

    def test_step(self, batch: dict, batch_idx: int) -> None:
        _, values = self.evaluate_batch(batch)
        per_image = {k: v.tolist() for k, v in values.items() if k != "loss"}
        for k, force in enumerate(batch["force"].tolist()):
            for test_set in ("all", force_bin(force)):
                if test_set is None:
                    continue
                collected = self.test_values(test_set)
                for key, v in per_image.items():
                    collected[key].append(v[k])
                collected["force"].append(force)
                collected["sequence"].append(batch["sequence"][k])

    def _log_panel(self, batch: dict, pred: torch.Tensor) -> None:
        """TensorBoard: the first validation images (rows), each as input | true mask | predicted mask."""
        tb = next((lg for lg in self.trainer.loggers if isinstance(lg, TensorBoardLogger)), None)
        if tb is None:
            return
        images = batch["image"][:PANEL_IMAGES]
        truth, pred = self.net.targets(batch["mask"][:PANEL_IMAGES]), pred[:PANEL_IMAGES]
        grey = images.clamp(0, 1).expand(-1, 3, -1, -1)
        rows = [torch.cat([g, label_overlay(g, t), label_overlay(g, p)], dim=-1) for g, t, p in zip(grey, truth, pred)]
        tb.experiment.add_image("val/input_truth_prediction", torch.cat(rows, dim=-2), global_step=self.global_step)

