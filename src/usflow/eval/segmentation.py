"""Metrics of vessel segmentation (thesis Section 5.3.2, Table 5.1): IoU and Dice per image, and force bins.

Masks and predictions are label images ``(B, H, W)`` in the dataset's convention (0 background, 1 vein,
2 artery; a two-class prediction labels every vessel 1). ``vessel_iou`` and ``dice`` count the vessel pixels
(labels > 0), so they apply to both label sets; ``iou_vein`` / ``iou_artery`` (and ``dice_vein`` / ``dice_artery``)
need a prediction that tells veins from arteries. IoU and Dice come from MONAI's ``compute_iou`` and
``compute_dice`` with ``ignore_empty=False``.

Empty classes: an image where neither the prediction nor the truth has a pixel of a class (e.g. a vein fully
collapsed at a high force, and predicted so) scores **1** for that class, perfect agreement on "nothing there";
where only one of them is empty it scores 0. Every image thus counts in every class's mean: one without a vein
rewards a model that predicts none there and penalises one that invents a vein. (:func:`usflow.eval.metrics.label_iou`,
for registration, leaves images without vessels NaN.)

Force bins (:data:`FORCE_BINS`): test images are also reported by probe force, in bins of the thesis's force
values: 2–6, 8–12, 14–18 and 20–22 N. Measured forces scatter around the commanded ones, so a bin ``(low, high)``
holds the forces in ``(low − 1, high + 1]``, the first such bin in order: the bins tile (1, 23] N (a 7 N frame
is in "2–6 N", a 7.1 N frame in "8–12 N") and only forces at most 1 N or above 23 N fall in none.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from monai.metrics import compute_dice, compute_iou

__all__ = ["FORCE_BINS", "SEGMENTATION_COLUMNS", "vessel_iou", "class_iou", "class_dice", "segmentation_metrics",
           "force_bin"]

FORCE_BINS = ((2, 6), (8, 12), (14, 18), (20, 22))  # newtons, the thesis's force values (inclusive)
FORCE_BIN_MARGIN_N = 1.0  # a bin (low, high) holds (low − margin, high + margin]
LABELS = ("background", "vein", "artery")  # the dataset's mask labels 0, 1, 2
# column → (header, format), as usflow.eval.tables
SEGMENTATION_COLUMNS = {
    "vessel_iou": ("vessel IoU", "{:.3f}"),
    "dice": ("vessel Dice", "{:.3f}"),
    "iou_vein": ("vein IoU", "{:.3f}"),
    "iou_artery": ("artery IoU", "{:.3f}"),
    "force": ("mean force N", "{:.1f}"),
    "val_vessel_iou": ("val vessel IoU", "{:.3f}"),  # the chosen checkpoint's validation score (Table 5.1)
}


def _check_labels(pred: torch.Tensor, truth: torch.Tensor) -> None:
    if pred.ndim != 3 or pred.shape != truth.shape:
        raise ValueError(f"pred, truth: expected label images (B, H, W) of one shape, got {tuple(pred.shape)} and "
                         f"{tuple(truth.shape)}")
    if pred.is_floating_point() or truth.is_floating_point():
        raise ValueError(f"pred, truth: expected integer labels, got {pred.dtype} and {truth.dtype}")


def _one_hot(labels: torch.Tensor, num_classes: int) -> torch.Tensor:
    """``(B, H, W)`` labels → ``(B, num_classes, H, W)`` float one-hot; a label outside [0, num_classes) is an error."""
    if labels.numel() and (labels.min() < 0 or labels.max() >= num_classes):
        raise ValueError(f"labels: expected values in [0, {num_classes}), got {labels.min()}–{labels.max()}")
    return F.one_hot(labels.long(), num_classes).permute(0, 3, 1, 2).float()


def class_iou(pred: torch.Tensor, truth: torch.Tensor, *, num_classes: int = 3) -> torch.Tensor:
    """IoU of every class per image: label images ``(B, H, W)`` × 2 → ``(B, num_classes)`` (1 where both lack
    the class)."""
    _check_labels(pred, truth)
    return compute_iou(_one_hot(pred, num_classes), _one_hot(truth, num_classes), ignore_empty=False)


def class_dice(pred: torch.Tensor, truth: torch.Tensor, *, num_classes: int = 3) -> torch.Tensor:
    """Dice of every class per image: label images ``(B, H, W)`` × 2 → ``(B, num_classes)`` (1 where both lack
    the class)."""
    _check_labels(pred, truth)
    return compute_dice(_one_hot(pred, num_classes), _one_hot(truth, num_classes), ignore_empty=False)


def vessel_iou(pred: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """IoU of the vessel pixels (labels > 0) per image: label images ``(B, H, W)`` × 2 → ``(B,)`` (1 where
    neither has a vessel)."""
    _check_labels(pred, truth)
    return class_iou((pred > 0).long(), (truth > 0).long(), num_classes=2)[:, 1]


def segmentation_metrics(pred: torch.Tensor, truth: torch.Tensor, *, per_class: bool = True) -> dict[str, torch.Tensor]:
    """Every metric per image, each ``(B,)``: ``vessel_iou`` and ``dice`` (vessel pixels, labels > 0) and, with
    ``per_class`` (a prediction labelling veins 1 and arteries 2), ``iou_vein``, ``iou_artery``, ``dice_vein``,
    ``dice_artery``."""
    out = {"vessel_iou": vessel_iou(pred, truth),
           "dice": class_dice((pred > 0).long(), (truth > 0).long(), num_classes=2)[:, 1]}
    if per_class:
        iou, dice = class_iou(pred, truth, num_classes=len(LABELS)), class_dice(pred, truth, num_classes=len(LABELS))
        for k, label in enumerate(LABELS[1:], start=1):
            out[f"iou_{label}"], out[f"dice_{label}"] = iou[:, k], dice[:, k]
    return out


def force_bin(force: float) -> str | None:
    """The name of the force bin (e.g. ``"2–6 N"``) holding a probe force in newtons: the first ``(low, high)`` of
    :data:`FORCE_BINS` with ``low − 1 < force ≤ high + 1``; ``None`` outside every bin."""
    for low, high in FORCE_BINS:
        if low - FORCE_BIN_MARGIN_N < force <= high + FORCE_BIN_MARGIN_N:
            return f"{low}–{high} N"
    return None
