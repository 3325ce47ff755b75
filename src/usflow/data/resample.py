"""Resampling of a dataset's arrays to another grid: images by area averaging, flows with their pixel lengths
scaled, label masks nearest; and of the frames a registrar is run on at another scale (:func:`resample_frames`,
:func:`resample_flows`)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["resize_images", "resize_flows", "resize_masks", "resample_frames", "resample_flows"]


def resize_images(images: torch.Tensor, size: int) -> torch.Tensor:
    """``(N, C, H, W)`` → ``(N, C, size, size·W/H)`` by area averaging (no resampling when already that size)."""
    if images.shape[-2] == size:
        return images
    return F.interpolate(images, size=_target(images, size), mode="area")


def resize_flows(flows: torch.Tensor, size: int) -> torch.Tensor:
    """Flows ``(N, 2, H, W)`` px → ``(N, 2, size, size·W/H)``, as :func:`resample_flows` resamples them."""
    return resample_flows(flows, _target(flows, size))


def resample_flows(flows: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Flows ``(N, 2, H, W)`` px → ``(N, 2, *size)`` (area averaging when shrinking, bilinear when growing), their
    pixel lengths scaled per axis with the grid (NaN stays NaN; no resampling when already that size)."""
    h, w = flows.shape[-2:]
    if (h, w) == tuple(size):
        return flows
    if size[0] < h or size[1] < w:
        out = F.interpolate(flows, size=size, mode="area")
    else:
        out = F.interpolate(flows, size=size, mode="bilinear", align_corners=False)
    scale = torch.tensor([size[1] / w, size[0] / h], dtype=flows.dtype, device=flows.device).view(1, 2, 1, 1)
    return out * scale


def resample_frames(frames: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Frames ``(N, C, H, W)`` in [0, 1] → ``(N, C, *size)`` (bicubic, antialiased when shrinking), kept in [0, 1]:
    the frames a registrar is run on at another scale."""
    shrinking = size[0] < frames.shape[-2] or size[1] < frames.shape[-1]
    return F.interpolate(frames, size=size, mode="bicubic", align_corners=False, antialias=shrinking).clamp(0, 1)


def resize_masks(masks: torch.Tensor, size: int) -> torch.Tensor:
    """Label masks ``(N, H, W)`` → the resized grid, nearest."""
    if masks.shape[-2] == size:
        return masks
    out = F.interpolate(masks[:, None].float(), size=_target(masks, size), mode="nearest")
    return out[:, 0].to(masks.dtype)


def _target(x: torch.Tensor, size: int) -> tuple[int, int]:
    h, w = x.shape[-2:]
    return size, max(1, round(w * size / h))
