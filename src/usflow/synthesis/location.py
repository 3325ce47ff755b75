"""What a force-conditioned generator starts from and what it returns.

A generator starts from one location's reference image ``I_r`` at ``F_r`` (2 N in the thesis), its deformed
image ``I_d`` at ``F_d`` (10 N), a registrar's flow ``u_d,r`` between them (``I_d(x) ≈ I_r(x + u(x))``, the
project convention of :mod:`usflow.flow`) and ``I_r``'s vessel mask, and returns images and masks at any
requested forces.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from usflow.flow import warp

__all__ = ["ForcePair", "Synthesis", "warp_mask"]


@dataclass(frozen=True)
class ForcePair:
    """One location's starting point: ``reference`` and ``deformed`` ``(1, H, W)`` in [0, 1], ``flow`` ``(2, H, W)``
    px (``deformed(x) ≈ reference(x + flow(x))``), forces in newtons, ``reference_mask`` and ``deformed_mask``
    ``(H, W)`` int labels or None."""

    reference: torch.Tensor
    deformed: torch.Tensor
    flow: torch.Tensor
    force_reference: float
    force_deformed: float
    reference_mask: torch.Tensor | None = None
    deformed_mask: torch.Tensor | None = None

    def __post_init__(self):
        shape = tuple(self.reference.shape)
        if len(shape) != 3 or shape[0] != 1 or tuple(self.deformed.shape) != shape:
            raise ValueError(f"ForcePair: reference and deformed must be (1, H, W) of one shape, got "
                             f"{shape} and {tuple(self.deformed.shape)}")
        if tuple(self.flow.shape) != (2, *shape[1:]):
            raise ValueError(f"ForcePair: flow must be (2, H, W) = {(2, *shape[1:])}, got {tuple(self.flow.shape)}")
        for name in ("reference_mask", "deformed_mask"):
            mask = getattr(self, name)
            if mask is not None and tuple(mask.shape) != shape[1:]:
                raise ValueError(f"ForcePair: {name} must be (H, W) = {shape[1:]}, got {tuple(mask.shape)}")
        if not self.force_deformed > self.force_reference:
            raise ValueError(f"ForcePair: force_deformed ({self.force_deformed} N) must exceed force_reference "
                             f"({self.force_reference} N)")


@dataclass(frozen=True)
class Synthesis:
    """Generated ``images`` ``(N, 1, H, W)`` in [0, 1] at ``forces`` ``(N,)`` N, the ``flows`` ``(N, 2, H, W)`` that
    moved the reference there, and ``masks`` ``(N, H, W)`` (the reference mask warped by them) or None."""

    forces: torch.Tensor
    images: torch.Tensor
    flows: torch.Tensor
    masks: torch.Tensor | None


def warp_mask(mask: torch.Tensor, flows: torch.Tensor) -> torch.Tensor:
    """A label mask ``(H, W)`` warped by each flow ``(N, 2, H, W)`` (nearest, so labels stay labels) → ``(N, H, W)``."""
    labels = mask.to(flows.dtype)[None, None].expand(len(flows), 1, *mask.shape)
    return warp(labels, flows, mode="nearest")[:, 0].round().to(mask.dtype)
