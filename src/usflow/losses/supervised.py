"""RAFT's supervised sequence loss, for pairs whose flow is known (synthetic-warp pre-training).

``L = Σ_i w_i · mean_valid ‖u_i − u_gt‖₁`` over the flows of every iteration, ``w_i ∝ γ^(N−1−i)``
(normalised to sum to 1, like :class:`usflow.losses.registration.UnsupervisedRegistrationLoss`).
Pixels whose true source lies outside the image (``valid`` false) are left out when the batch has
``valid``. This loss needs ground truth: usflow uses it only on synthetic warps of unlabelled frames
(:mod:`usflow.data.synthetic`), never on the phantom's simulated flow, so U-RAFT stays unsupervised
with respect to the data it registers.
"""

from __future__ import annotations

import torch
from torch import nn

from usflow.losses.registration import check_decay, iteration_flows, sequence_flow_error


class SupervisedFlowLoss(nn.Module):
    """``loss(net=..., batch=...)`` → ``{"loss", "epe"}``; the batch needs ``flow`` ``(B, 2, H, W)``."""

    def __init__(self, *, gamma: float = 0.8):
        super().__init__()
        check_decay(gamma)
        self.gamma = gamma

    def forward(self, *, net, batch: dict) -> dict[str, torch.Tensor]:
        if "flow" not in batch:
            raise KeyError("supervised flow loss needs ground-truth 'flow' in the batch (data=synthetic_warps)")
        gt = batch["flow"]
        valid = batch.get("valid")
        flows = iteration_flows(net, batch["deformed"], batch["reference"])
        loss = sequence_flow_error(flows, gt, valid, self.gamma)
        weight = torch.ones_like(gt[:, 0]) if valid is None else valid.float()
        epe = (torch.linalg.vector_norm(flows[-1].detach() - gt, dim=1) * weight).sum() / weight.sum().clamp(min=1.0)
        return {"loss": loss, "epe": epe}
