"""The registration interface every method implements, learned or classical."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import torch
from torch import nn

from usflow.flow import flow_to_numpy, flow_to_torch


class Registrar(nn.Module, ABC):
    """``forward(deformed, reference)`` → flow.

    Inputs ``(B, 1, H, W)`` float in [0, 1]; output ``(B, 2, H, W)`` float32 in the project convention
    ``deformed(x) ≈ reference(x + flow(x))`` (:mod:`usflow.flow`). ``trainable`` says whether fitting
    can change it. ``conditions``: batch keys (e.g. ``("force_reference", "force_deformed")``) a method takes
    besides the images, as keyword arguments of ``forward``; :class:`~usflow.tasks.registration.RegistrationTask`
    passes them from each batch.
    """

    conditions: tuple[str, ...] = ()

    @abstractmethod
    def forward(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor: ...

    @property
    def trainable(self) -> bool:
        return any(p.requires_grad for p in self.parameters())


class PairwiseRegistrar(Registrar):
    """A registrar defined on one numpy pair at a time (classical methods); batches are looped.
    ``flow_init`` ``(B, 2, H, W)``: a warm start each method refines (e.g. a network's flow); a pair's all-zero
    warm start counts as none, so a pipeline (identity → method) equals the method."""

    @abstractmethod
    def register_pair(self, deformed: np.ndarray, reference: np.ndarray, flow_init: np.ndarray | None = None) -> np.ndarray:
        """``(H, W)`` uint8 images (and an optional ``(H, W, 2)`` warm start) → ``(H, W, 2)`` float32 flow,
        ``deformed(x) ≈ reference(x + flow(x))``."""

    def __deepcopy__(self, memo: dict) -> "PairwiseRegistrar":
        """A new registrar of the same ``config``: it holds no learned state, and OpenCV's objects cannot be copied."""
        return type(self)(**self.config)

    @torch.no_grad()
    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        to_u8 = lambda t: (t.detach().clamp(0, 1) * 255).round().to(torch.uint8).cpu().numpy()  # noqa: E731
        d, r = to_u8(deformed[:, 0]), to_u8(reference[:, 0])
        # a zero warm start is no warm start (OpenCV would otherwise take a slightly different path from zero)
        inits = [None] * d.shape[0] if flow_init is None else [_nonzero_or_none(flow_to_numpy(f)) for f in flow_init.detach().cpu()]
        flows = [flow_to_torch(self.register_pair(d[i], r[i], inits[i])) for i in range(d.shape[0])]
        return torch.stack(flows).to(deformed.device)


class IdentityRegistrar(Registrar):
    """Zero flow: the "no registration" row of every table."""

    @property
    def config(self) -> dict:
        """Constructor arguments (none): what a pipeline or checkpoint records to rebuild it."""
        return {}

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        b, _, h, w = deformed.shape
        return deformed.new_zeros((b, 2, h, w))


def _nonzero_or_none(flow: np.ndarray) -> np.ndarray | None:
    return flow if flow.any() else None


def check_pair_batch(deformed: torch.Tensor, reference: torch.Tensor) -> None:
    """Every registrar's input check: two ``(B, 1, H, W)`` tensors of one shape."""
    if deformed.ndim != 4 or deformed.shape[1] != 1 or deformed.shape != reference.shape:
        raise ValueError(
            f"registrar: expected deformed and reference of the same shape (B, 1, H, W), "
            f"got {tuple(deformed.shape)} and {tuple(reference.shape)}"
        )


def check_flow_init(flow_init: torch.Tensor | None, deformed: torch.Tensor) -> None:
    """A warm start, when given, must be one ``(B, 2, H, W)`` flow per pair of ``deformed`` ``(B, 1, H, W)``."""
    expected = (deformed.shape[0], 2, *deformed.shape[-2:])
    if flow_init is not None and tuple(flow_init.shape) != expected:
        raise ValueError(f"flow_init: expected {expected}, got {tuple(flow_init.shape)}")
