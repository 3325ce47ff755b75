"""The vessel segmentation network of thesis Section 5.3.2: MONAI's residual U-Net on one B-mode channel.

The U-Net (Ronneberger et al., MICCAI 2015, in MONAI's residual form: ``num_res_units`` residual units per level,
instance norm, PReLU) halves the resolution ``len(channels) − 1`` times with stride-2 convolutions. Inputs of any
size are padded (replicate) inside to multiples of ``2 ** (len(channels) − 1)`` and the logits cropped back, so
the output always has the input's size.

Two label sets, chosen by ``mode``:

- ``"classes"``: 3 classes, the dataset's mask labels themselves (0 background, 1 vein, 2 artery);
- ``"vessel"``: 2 classes, background and vessel (every label > 0).

This is the network and nothing else; its loss is :mod:`usflow.losses.segmentation`, its training
:mod:`usflow.tasks.segmentation`.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from monai.networks.nets import UNet
from torch import nn

__all__ = ["CLASS_NAMES", "VesselSegmenter"]

# mode → the name of each output class, in class-index order
CLASS_NAMES = {"classes": ("background", "vein", "artery"), "vessel": ("background", "vessel")}


class VesselSegmenter(nn.Module):
    """``forward(image)`` → logits ``(B, n_classes, H, W)``; :meth:`predict` → labels; :meth:`targets` → the class
    indices a dataset mask becomes in this ``mode``.

    ``channels``: feature channels per level (each level after the first halves the resolution); ``num_res_units``:
    residual units per convolution block; ``dropout``: dropout probability inside the blocks. The defaults have
    401,940 parameters in ``"classes"`` mode (401,605 in ``"vessel"`` mode). :attr:`config` (the constructor's
    arguments) rebuilds the network.
    """

    def __init__(self, *, mode: str = "classes", channels: Sequence[int] = (16, 32, 64, 128), num_res_units: int = 2,
                 dropout: float = 0.0):
        super().__init__()
        if mode not in CLASS_NAMES:
            raise ValueError(f"mode: expected one of {sorted(CLASS_NAMES)}, got {mode!r}")
        channels = tuple(channels)
        if len(channels) < 2 or not all(isinstance(c, int) and not isinstance(c, bool) and c > 0 for c in channels):
            raise ValueError(f"channels: expected at least 2 positive integers (one per level), got {list(channels)}")
        if isinstance(num_res_units, bool) or not isinstance(num_res_units, int) or num_res_units < 0:
            raise ValueError(f"num_res_units: expected an integer >= 0, got {num_res_units!r}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout: expected a probability in [0, 1), got {dropout}")
        self.mode = mode
        self.class_names = CLASS_NAMES[mode]
        self.n_classes = len(self.class_names)
        self.multiple = 2 ** (len(channels) - 1)  # inputs are padded to multiples of this
        self.config = {"mode": mode, "channels": list(channels), "num_res_units": num_res_units,
                       "dropout": float(dropout)}
        self.unet = UNet(spatial_dims=2, in_channels=1, out_channels=self.n_classes, channels=channels,
                         strides=(2,) * (len(channels) - 1), num_res_units=num_res_units, dropout=dropout)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """Images ``(B, 1, H, W)`` in [0, 1] → logits ``(B, n_classes, H, W)``."""
        if image.ndim != 4 or image.shape[1] != 1:
            raise ValueError(f"image: expected a batch (B, 1, H, W) of grayscale images, got {tuple(image.shape)}")
        h, w = image.shape[-2:]
        pad_h, pad_w = -h % self.multiple, -w % self.multiple
        padded = F.pad(image, (0, pad_w, 0, pad_h), mode="replicate") if pad_h or pad_w else image
        return self.unet(padded)[..., :h, :w]

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        """Dataset masks ``(B, H, W)`` (labels 0 background, 1 vein, 2 artery) → class indices ``(B, H, W)`` int64
        for this mode (``"vessel"``: every label > 0 is class 1)."""
        if mask.ndim != 3 or mask.is_floating_point():
            raise ValueError(f"mask: expected integer labels (B, H, W), got {mask.dtype} {tuple(mask.shape)}")
        if mask.numel() and (mask.min() < 0 or mask.max() > 2):
            raise ValueError(f"mask: expected labels 0 (background), 1 (vein), 2 (artery), "
                             f"got {mask.min()}–{mask.max()}")
        return (mask > 0).long() if self.mode == "vessel" else mask.long()

    @torch.no_grad()
    def predict(self, image: torch.Tensor) -> torch.Tensor:
        """Images ``(B, 1, H, W)`` in [0, 1] → labels ``(B, H, W)`` int64 in the dataset's convention (``"classes"``:
        0/1/2 as the masks; ``"vessel"``: 0 background, 1 vessel). The caller chooses train or eval mode."""
        return self(image).argmax(dim=1)
