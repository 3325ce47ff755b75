"""The U-Net's segmentation loss (thesis Section 5.3.2): soft Dice plus cross-entropy, as MONAI's ``DiceCELoss``.

``loss = dice_weight · L_dice + ce_weight · L_ce`` on logits and class indices. ``L_dice`` is MONAI's ``DiceLoss``
(softmax of the logits against the one-hot targets, every class including the background, averaged over images
and classes); ``L_ce`` is torch's cross-entropy averaged over pixels. The sum equals
``DiceCELoss(to_onehot_y=True, softmax=True, lambda_dice=dice_weight, lambda_ce=ce_weight)``; the two parts are
computed separately so that each can be logged.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from monai.losses import DiceLoss
from torch import nn

__all__ = ["SegmentationLoss"]


class SegmentationLoss(nn.Module):
    """``forward(logits (B, C, H, W), target (B, H, W) int64 class indices in [0, C))`` → dict of scalars
    ``loss``, ``dice`` and ``ce`` (the weighted sum and its unweighted parts)."""

    def __init__(self, *, dice_weight: float = 1.0, ce_weight: float = 1.0):
        super().__init__()
        for name, value in (("dice_weight", dice_weight), ("ce_weight", ce_weight)):
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{name}: expected a finite weight >= 0, got {value}")
        if dice_weight == ce_weight == 0:
            raise ValueError("dice_weight, ce_weight: expected at least one weight > 0, got both 0")
        self.dice_weight = float(dice_weight)
        self.ce_weight = float(ce_weight)
        self.dice_loss = DiceLoss(to_onehot_y=True, softmax=True)

    def forward(self, logits: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        if logits.ndim != 4 or target.shape != (logits.shape[0], *logits.shape[2:]):
            raise ValueError(f"logits, target: expected (B, C, H, W) and (B, H, W) of one batch and size, "
                             f"got {tuple(logits.shape)} and {tuple(target.shape)}")
        if target.is_floating_point():
            raise ValueError(f"target: expected integer class indices, got {target.dtype}")
        target = target.long()
        dice = self.dice_loss(logits, target[:, None])
        ce = F.cross_entropy(logits, target)
        return {"loss": self.dice_weight * dice + self.ce_weight * ce, "dice": dice, "ce": ce}
