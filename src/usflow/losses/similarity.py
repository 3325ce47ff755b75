"""Image similarity losses: 1 − MS-SSIM (pytorch-msssim) with a documented fallback for small images."""

from __future__ import annotations

import torch
from pytorch_msssim import ms_ssim, ssim

MS_SSIM_LEVELS = 5  # pytorch-msssim's default weights: 5 scales, 4 halvings


def ms_ssim_window(side: int, preferred: int = 11) -> int | None:
    """Largest odd Gaussian window ≤ ``preferred`` that MS-SSIM accepts for an image side.

    pytorch-msssim requires ``side > (win_size − 1) · 2**4``. Returns None when not even a 3-px window
    fits (side ≤ 32): then single-scale SSIM is used instead.
    """
    win = preferred
    while win >= 3 and not side > (win - 1) * 2 ** (MS_SSIM_LEVELS - 1):
        win -= 2
    return win if win >= 3 else None


def ms_ssim_loss(a: torch.Tensor, b: torch.Tensor, *, win_size: int = 11) -> torch.Tensor:
    """``1 − MS-SSIM(a, b)`` averaged over the batch; ``a``, ``b`` ``(B, 1, H, W)`` in [0, 1].

    Fallback for images too small for the window: the window shrinks (11 → 9 → … → 3) until MS-SSIM
    accepts the size (≥ 49 px side for 3 px); below that, single-scale SSIM with a 3-px window.
    Always computed in float32, also under mixed precision: SSIM's variances are differences of means of
    squares, which bfloat16's 8-bit mantissa would cancel away.
    """
    win = ms_ssim_window(min(a.shape[-2:]), win_size)
    with torch.autocast(a.device.type, enabled=False):
        a, b = a.float(), b.float()
        if win is None:
            return 1.0 - ssim(a, b, data_range=1.0, win_size=3)
        return 1.0 - ms_ssim(a, b, data_range=1.0, win_size=win)
