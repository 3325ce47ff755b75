"""Gaussian smoothing of a flow as a pipeline stage (:class:`usflow.pipeline.Pipeline`)."""

from __future__ import annotations

import torch

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.filters import gaussian_smooth


class FlowSmoothing(Registrar):
    """``forward(deformed, reference, flow_init)`` → ``flow_init`` ``(B, 2, H, W)`` blurred by a Gaussian of
    ``sigma`` px (zero flow without one). It looks at no image: between a network and a classical method it
    keeps the large-scale shape of a flow and drops its speckle-scale noise."""

    def __init__(self, *, sigma: float):
        super().__init__()
        if sigma < 0:
            raise ValueError(f"sigma: expected a width >= 0 px, got {sigma}")
        self.config = {"sigma": float(sigma)}

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        if flow_init is None:
            b, _, h, w = deformed.shape
            return deformed.new_zeros((b, 2, h, w))
        return gaussian_smooth(flow_init, self.config["sigma"])
