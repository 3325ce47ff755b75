"""Gaussian smoothing of image or flow batches (torchvision's differentiable ``gaussian_blur``)."""

from __future__ import annotations

import torch
from torchvision.transforms.functional import gaussian_blur


def gaussian_smooth(tensor: torch.Tensor, sigma: float) -> torch.Tensor:
    """``(B, C, H, W)`` → the same shape, each channel blurred by a Gaussian of ``sigma`` px (kernel ±3σ,
    reflected borders); ``sigma`` 0 returns the input. Differentiable (used inside losses and networks)."""
    if sigma < 0:
        raise ValueError(f"sigma: expected a width >= 0 px, got {sigma}")
    if sigma == 0:
        return tensor
    size = 2 * round(3 * sigma) + 1
    limit = 2 * min(tensor.shape[-2:]) - 1  # reflect padding needs the kernel within twice the side
    size = min(size, limit if limit % 2 else limit - 1)
    return gaussian_blur(tensor, [size, size], [sigma, sigma])
