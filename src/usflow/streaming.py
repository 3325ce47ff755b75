"""Registration of a video to one fixed frame, frame by frame (respiratory compensation, needle tracking).

:class:`StreamingRegistrar` keeps what a video's fixed reference lets it keep (a network's features of the
reference frame, :meth:`usflow.models.raft.RAFTRegistrar.encode_reference`) and warm-starts each new frame from
the previous frame's flow, which is close to the new one at video rates. Flows are in the project convention:
``frame(x) ≈ reference(x + flow(x))``.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterable

import numpy as np
import torch
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar
from usflow.eval.criteria import warped_similarity
from usflow.flow import flow_to_numpy
from usflow.registration import as_unit_float, registrar_for

__all__ = ["StreamingRegistrar", "register_sequence", "image_batch", "takes_warm_start"]


def takes_warm_start(registrar: Registrar) -> bool:
    """Whether ``registrar.forward`` accepts a ``flow_init``."""
    return "flow_init" in inspect.signature(registrar.forward).parameters


ROLES = ("reference", "deformed")


class StreamingRegistrar:
    """``stream(frame)`` → the flow ``(H, W, 2)`` float32 between the fixed frame and ``frame``.

    ``registrar``: any :class:`~usflow.baselines.base.Registrar`; ``fixed``: ``(H, W)`` uint8 or float in [0, 1].
    ``fixed_role``: "reference" — flows ``u`` with ``frame(x) ≈ fixed(x + u(x))`` (the dataset's ground-truth
    direction); "deformed" — flows with ``fixed(x) ≈ frame(x + u(x))``, so ``warp(frame, u) ≈ fixed``: motion
    compensation onto the fixed frame. ``warm_start``: each frame starts from the flow of the frame before it
    (registrars that take a ``flow_init``; the first frame starts from zero). ``restart_when_worse`` (with
    ``warm_start``): each frame is also registered from zero, and the flow whose warped image matches the other
    image better (the SSIM of the criterion's photometric gain, :func:`usflow.eval.criteria.warped_similarity`;
    no ground truth) is kept and handed on: a tracker that falls back to zero where its warm start has drifted,
    at two registrations per frame. A registrar with ``encode`` (RAFT) encodes the fixed frame once. :meth:`reset`
    starts again without rebuilding the registrar. Frames go to the device of the registrar's parameters (a
    network moved to a GPU tracks there); flows come back as numpy.
    """

    def __init__(self, registrar: Registrar, fixed: np.ndarray, *, fixed_role: str = "reference", warm_start: bool = True,
                 restart_when_worse: bool = False):
        if fixed_role not in ROLES:
            raise ValueError(f"fixed_role: expected one of {', '.join(ROLES)}, got {fixed_role!r}")
        if warm_start and not takes_warm_start(registrar):
            raise ValueError(f"warm_start: {type(registrar).__name__} takes no flow_init; use warm_start=False")
        if restart_when_worse and not warm_start:
            raise ValueError("restart_when_worse: compares a warm start with a start from zero; it needs warm_start=True")
        self.restart_when_worse = restart_when_worse
        self.registrar = registrar.eval()
        self.device = next(registrar.parameters(), torch.empty(0)).device
        self.fixed_role = fixed_role
        self.warm_start = warm_start
        self.reset(fixed)

    def reset(self, fixed: np.ndarray | None = None) -> None:
        """Forget the previous flow; with ``fixed``, register to that frame from now on."""
        if fixed is not None:
            self._fixed = image_batch(fixed, "fixed").to(self.device)
            encode = getattr(self.registrar, "encode", None)
            with torch.no_grad():
                self._features = encode(self._fixed) if encode is not None else None
        self._previous: torch.Tensor | None = None

    @torch.no_grad()
    def __call__(self, frame: np.ndarray) -> np.ndarray:
        moving = image_batch(frame, "frame").to(self.device)
        if moving.shape != self._fixed.shape:
            raise ValueError(f"frame: expected the fixed frame's shape {tuple(self._fixed.shape[-2:])}, "
                             f"got {tuple(moving.shape[-2:])}")
        deformed, reference = (moving, self._fixed) if self.fixed_role == "reference" else (self._fixed, moving)
        start = self._previous if self.warm_start else None
        flow = self._register(deformed, reference, start)
        if self.restart_when_worse and start is not None:
            cold = self._register(deformed, reference, None)
            warm_match, cold_match = (warped_similarity(reference, deformed, f).item() for f in (flow, cold))
            if cold_match > warm_match:
                flow = cold
        self._previous = flow
        return flow_to_numpy(flow[0]).astype(np.float32)

    def _register(self, deformed: torch.Tensor, reference: torch.Tensor, start: torch.Tensor | None) -> torch.Tensor:
        """The registrar's flow ``(1, 2, H, W)`` from ``start`` (``None``: zero), with the fixed frame's cached features."""
        kwargs = {} if start is None else {"flow_init": start}
        if self._features is None:
            return self.registrar(deformed, reference, **kwargs)
        features = {f"{self.fixed_role}_features": self._features}
        return self.registrar.iterations(deformed, reference, **kwargs, **features)[-1]


def image_batch(image: np.ndarray, name: str = "image") -> torch.Tensor:
    """``(H, W)`` uint8 or [0, 1] float → ``(1, 1, H, W)`` float32."""
    return torch.from_numpy(as_unit_float(np.asarray(image)[None], name))[:, None]


def register_sequence(frames: Iterable[np.ndarray] | np.ndarray, *, method: str = "uraft", checkpoint: str | None = None,
                      registrar: Registrar | None = None, fixed: int = 0, fixed_role: str = "reference",
                      warm_start: bool = True, restart_when_worse: bool = False, num_iters: int | None = None,
                      progress: bool = False) -> np.ndarray:
    """Flows ``(N, H, W, 2)`` between frame ``fixed`` of ``frames`` (``(N, H, W)``) and every frame, in order.

    ``fixed_role`` as in :class:`StreamingRegistrar`: "reference" gives flows from the fixed frame to each frame
    (``frames[i](x) ≈ frames[fixed](x + u_i(x))``), "deformed" the flows that warp each frame onto it
    (``warp(frames[i], u_i) ≈ frames[fixed]``). The registrar is ``registrar`` if given, else
    :func:`usflow.registration.registrar_for` (``method``, ``checkpoint``, ``num_iters`` as in
    :func:`usflow.register`). ``warm_start`` and ``restart_when_worse`` as in :class:`StreamingRegistrar` (a
    registrar that takes no warm start, e.g. "identity", registers every frame from zero).
    """
    frames = np.asarray(frames)
    if frames.ndim != 3 or len(frames) < 1:
        raise ValueError(f"frames: expected (N, H, W) grayscale frames, got shape {frames.shape}")
    if not 0 <= fixed < len(frames):
        raise ValueError(f"fixed: expected a frame index in 0..{len(frames) - 1}, got {fixed}")
    net = registrar if registrar is not None else registrar_for(method, checkpoint, num_iters)
    warm = warm_start and takes_warm_start(net)
    stream = StreamingRegistrar(net, frames[fixed], fixed_role=fixed_role, warm_start=warm,
                                restart_when_worse=restart_when_worse and warm)
    bar = tqdm(frames, desc=f"registering {len(frames)} frames", unit="frame", disable=not progress)
    return np.stack([stream(frame) for frame in bar])
