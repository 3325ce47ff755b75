"""Resampling of a dataset's arrays to another grid: images by area averaging, flows with their pixel lengths
scaled, label masks nearest."""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["resize_images", "resize_flows", "resize_masks"]


def resize_images(images: torch.Tensor, size: int) -> torch.Tensor:
    """``(N, C, H, W)`` → ``(N, C, size, size·W/H)`` by area averaging (no resampling when already that size)."""
    if images.shape[-2] == size:
        return images
    return F.interpolate(images, size=_target(images, size), mode="area")


def resize_flows(flows: torch.Tensor, size: int) -> torch.Tensor:
    """Flows ``(N, 2, H, W)`` px → the resized grid, their pixel lengths scaled with it (NaN stays NaN)."""
    if flows.shape[-2] == size:
        return flows
    h, w = flows.shape[-2:]
    out = F.interpolate(flows, size=_target(flows, size), mode="area")
    scale = torch.tensor([out.shape[-1] / w, out.shape[-2] / h], dtype=flows.dtype).view(1, 2, 1, 1)
    return out * scale


def resize_masks(masks: torch.Tensor, size: int) -> torch.Tensor:
    """Label masks ``(N, H, W)`` → the resized grid, nearest."""
    if masks.shape[-2] == size:
        return masks
    out = F.interpolate(masks[:, None].float(), size=_target(masks, size), mode="nearest")
    return out[:, 0].to(masks.dtype)


def _target(x: torch.Tensor, size: int) -> tuple[int, int]:
    h, w = x.shape[-2:]
    return size, max(1, round(w * size / h))
