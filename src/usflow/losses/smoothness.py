"""Second-order flow smoothness.

The thesis writes L_smooth = mean(∂²u/∂x² + ∂²u/∂y²) (Eq 4.2). As written it is signed and can be
negative (and is zero for any harmonic field), so minimising it does not smooth. usflow uses the
non-negative second-order penalty mean(|∂²u/∂x²| + |∂²u/∂y²|) over both flow channels — zero exactly
for affine flows, as the thesis's intent (penalise bending, not translation or uniform compression).
"""

from __future__ import annotations

import torch


def second_order_smoothness(flow: torch.Tensor) -> torch.Tensor:
    """``(B, 2, H, W)`` flow → scalar mean(|u_xx| + |u_yy|) (central second differences, interior pixels)."""
    if flow.ndim != 4 or flow.shape[1] != 2 or min(flow.shape[-2:]) < 3:
        raise ValueError(f"second_order_smoothness: expected a (B, 2, H, W) flow with H, W >= 3, got {tuple(flow.shape)}")
    u_xx = flow[..., :, 2:] - 2 * flow[..., :, 1:-1] + flow[..., :, :-2]
    u_yy = flow[..., 2:, :] - 2 * flow[..., 1:-1, :] + flow[..., :-2, :]
    return u_xx.abs().mean() + u_yy.abs().mean()
