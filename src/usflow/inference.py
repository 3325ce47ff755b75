"""A registrar prepared once for fast inference: on a device, in inference mode, in reduced precision.

:class:`InferenceRegistrar` wraps any :class:`~usflow.baselines.base.Registrar` (a network, a pipeline or a
classical method) and is reused across calls (:func:`usflow.register` keeps one per checkpoint, device and
precision). Under ``bfloat16`` / ``float16`` autocast, RAFT keeps its correlation volume, its lookups and the
coordinates in float32 (:mod:`usflow.models.raft`); classical stages run on the CPU whatever the device.
"""

from __future__ import annotations

import copy
from contextlib import nullcontext

import torch

from usflow.baselines.base import Registrar

PRECISIONS = {"float32": None, "bfloat16": torch.bfloat16, "float16": torch.float16}


def checked_device(device: str | torch.device) -> torch.device:
    """``device`` as a :class:`torch.device` that exists here; anything else is a one-line ValueError."""
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"device: expected a torch device such as 'cpu' or 'cuda', got {device!r}") from None
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device: {device!r} is not available here (torch.cuda.is_available() is False); use 'cpu'")
    if resolved.type not in ("cpu", "cuda"):
        raise ValueError(f"device: expected 'cpu' or 'cuda', got {device!r}")
    return resolved


def checked_precision(precision: str) -> torch.dtype | None:
    """The autocast dtype of ``precision`` (``None`` for float32); anything else is a one-line ValueError."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision: expected one of {', '.join(PRECISIONS)}, got {precision!r}")
    return PRECISIONS[precision]


class InferenceRegistrar:
    """``run(deformed, reference, flow_init=None)`` → flow ``(B, 2, H, W)`` float32 on :attr:`device`.

    ``registrar``: any registrar; it is copied, never changed (the copy is moved to ``device``, in eval mode).
    ``precision``: "float32", or "bfloat16" / "float16" autocast on ``device``. ``channels_last``: the
    convolutions' memory layout (usually faster on GPUs). ``compile``: :func:`torch.compile` (on a GPU with
    CUDA graphs, ``mode="reduce-overhead"``), worth it for many calls at one image size and iteration count;
    the first call compiles (minutes). Inputs ``(B, 1, H, W)`` in [0, 1] (``flow_init`` ``(B, 2, H, W)``) are
    moved to ``device`` (the registrar checks them); every call runs under :func:`torch.inference_mode`.
    """

    def __init__(self, registrar: Registrar, *, device: str | torch.device = "cpu", precision: str = "float32",
                 channels_last: bool = False, compile: bool = False):
        if not isinstance(registrar, Registrar):
            raise ValueError(f"registrar: expected a usflow Registrar, got {type(registrar).__name__}")
        self.device = checked_device(device)
        self._dtype = checked_precision(precision)
        self.net = copy.deepcopy(registrar).to(self.device).eval()
        if channels_last:
            self.net = self.net.to(memory_format=torch.channels_last)
        self._forward = self.net
        if compile:
            self._forward = torch.compile(self.net, mode="reduce-overhead" if self.device.type == "cuda" else None)

    def _autocast(self):
        return nullcontext() if self._dtype is None else torch.autocast(self.device.type, dtype=self._dtype)

    def __call__(self, deformed: torch.Tensor, reference: torch.Tensor,
                 flow_init: torch.Tensor | None = None) -> torch.Tensor:
        extra = {} if flow_init is None else {"flow_init": flow_init.to(self.device, torch.float32)}
        with torch.inference_mode(), self._autocast():
            on_device = (image.to(self.device, torch.float32) for image in (deformed, reference))
            flow = self._forward(*on_device, **extra)
        return flow.float()
