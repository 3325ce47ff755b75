"""K_const: the constant-stiffness model of thesis Eq 5.1.

With one stiffness K for the whole compression, ΔF_d,r = K·u_d,r and ΔF_new,r = K·u_new,r, so the flow at any
force is the measured one scaled linearly:

    u_new,r = (F_new − F_r) / (F_d − F_r) · u_d,r,      I_new = warp(I_r, u_new,r)   (the spatial transformer)

and the reference's vessel mask is warped with its image. The flow ``u_d,r`` comes from any registrar (U-RAFT
in the thesis) or, to separate the model's error from the flow's, from the ground truth.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from usflow.flow import warp
from usflow.synthesis.location import ForcePair, Synthesis, warp_mask

__all__ = ["scale_flow", "ConstantStiffness"]


def scale_flow(flow: torch.Tensor, force_reference: float, force_deformed: float, forces: torch.Tensor) -> torch.Tensor:
    """Eq 5.1: ``flow`` ``(2, H, W)`` measured at ``force_deformed`` → ``(N, 2, H, W)`` at each of ``forces`` ``(N,)``."""
    if force_deformed == force_reference:
        raise ValueError(f"force_deformed: must differ from force_reference ({force_reference} N) to scale a flow")
    scale = (forces.to(flow.dtype) - force_reference) / (force_deformed - force_reference)
    return scale.view(-1, 1, 1, 1) * flow[None]


class ConstantStiffness:
    """``generate(pair, forces)`` → :class:`~usflow.synthesis.location.Synthesis`: the reference warped by the pair's
    flow scaled to each force (Eq 5.1), and its mask with it. Forces below ``F_r`` extrapolate the other way."""

    name = "kconst"

    def generate(self, pair: ForcePair, forces: Sequence[float] | torch.Tensor) -> Synthesis:
        forces = torch.as_tensor(forces, dtype=torch.float32).reshape(-1)
        flows = scale_flow(pair.flow.float(), pair.force_reference, pair.force_deformed, forces)
        images = warp(pair.reference.float()[None].expand(len(forces), -1, -1, -1), flows).clamp(0.0, 1.0)
        masks = None if pair.reference_mask is None else warp_mask(pair.reference_mask, flows)
        return Synthesis(forces=forces, images=images, flows=flows, masks=masks)
