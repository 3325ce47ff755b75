"""Phy-UGen's losses (thesis Eqs 5.2–5.5), over every predicted step of a rollout.

- Eq 5.2, the image loss: ``α [β L_ssim(I, I'_img) + (1−β) L_mse(I, I'_img)] + (1−α) [β L_ssim(I, I'_flow) +
  (1−β) L_mse(I, I'_flow)]``, where ``I'_img`` is the image branch's image and ``I'_flow = warp(I_1, u')`` the flow
  branch's (the thesis's parentheses are unbalanced; this is the reading in which α weighs the branches and β
  SSIM against MSE, as its text says). ``L_ssim = 1 − MS-SSIM`` (:func:`usflow.losses.similarity.ms_ssim_loss`,
  the thesis's "multi-scale structural similarity loss"); ``L_mse`` is a mean over pixels, not the thesis's sum,
  so the weights do not depend on the image size.
- Eq 5.4, the flow loss: ``γ L_mse(u, u') + (1−γ) L_smooth(u')`` against the registrar's flows ``u``, with the
  second-order smoothness of Eq 5.5 in usflow's non-negative form (:mod:`usflow.losses.smoothness`).
- The total: ``L_image + flow_weight · L_flow`` (flows in px); PhyDNet's moment loss is added by the training task,
  which owns the network (losses never import models).
"""

from __future__ import annotations

import torch
from torch import nn

from usflow.losses.similarity import ms_ssim_loss
from usflow.losses.smoothness import second_order_smoothness

__all__ = ["SynthesisLoss"]


def _frames(x: torch.Tensor) -> torch.Tensor:
    """``(B, T, C, H, W)`` → ``(B·T, C, H, W)``."""
    return x.flatten(0, 1)


def _weight(value: float, name: str) -> float:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name}: expected a weight in [0, 1], got {value}")
    return float(value)


class SynthesisLoss(nn.Module):
    """``forward(target_images, target_flows, images, warped, flows)`` → dict of scalars ``loss``, ``image``,
    ``flow`` (and their parts ``ssim_image``, ``mse_image``, ``ssim_warped``, ``mse_warped``, ``mse_flow``,
    ``smoothness``). Images ``(B, T, 1, H, W)`` in [0, 1], flows ``(B, T, 2, H, W)`` px: targets and predictions of
    the same T steps."""

    def __init__(self, *, alpha: float = 0.5, beta: float = 0.85, gamma: float = 0.9, flow_weight: float = 0.05):
        super().__init__()
        self.alpha = _weight(alpha, "alpha")
        self.beta = _weight(beta, "beta")
        self.gamma = _weight(gamma, "gamma")
        if flow_weight < 0:
            raise ValueError(f"flow_weight: expected >= 0, got {flow_weight}")
        self.flow_weight = float(flow_weight)

    def forward(self, target_images: torch.Tensor, target_flows: torch.Tensor, images: torch.Tensor,
                warped: torch.Tensor, flows: torch.Tensor) -> dict[str, torch.Tensor]:
        for name, x, channels in (("target_images", target_images, 1), ("images", images, 1), ("warped", warped, 1),
                                  ("target_flows", target_flows, 2), ("flows", flows, 2)):
            if x.ndim != 5 or x.shape[2] != channels or x.shape[:2] != target_images.shape[:2] \
                    or x.shape[-2:] != target_images.shape[-2:]:
                raise ValueError(f"{name}: expected (B, T, {channels}, H, W) = "
                                 f"{(*target_images.shape[:2], channels, *target_images.shape[-2:])}, got {tuple(x.shape)}")
        frames = _frames
        truth = frames(target_images)
        parts = {
            "ssim_image": ms_ssim_loss(frames(images), truth),
            "mse_image": (frames(images) - truth).square().mean(),
            "ssim_warped": ms_ssim_loss(frames(warped), truth),
            "mse_warped": (frames(warped) - truth).square().mean(),
            "mse_flow": (flows - target_flows).square().mean(),
            "smoothness": second_order_smoothness(frames(flows)),
        }
        a, b, g = self.alpha, self.beta, self.gamma
        image = a * (b * parts["ssim_image"] + (1 - b) * parts["mse_image"]) \
            + (1 - a) * (b * parts["ssim_warped"] + (1 - b) * parts["mse_warped"])
        flow = g * parts["mse_flow"] + (1 - g) * parts["smoothness"]
        return {"loss": image + self.flow_weight * flow, "image": image, "flow": flow, **parts}
