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
    # odd, and within twice the side minus one (reflect padding needs it)
    size = min(2 * round(3 * sigma) + 1, 2 * min(tensor.shape[-2:]) - 1)
    return gaussian_blur(tensor, [size, size], [sigma, sigma])
