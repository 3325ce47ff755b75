"""Registration of a video to one reference frame, frame by frame (respiratory compensation, needle tracking).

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
from usflow.flow import flow_to_numpy
from usflow.registration import as_unit_float, registrar_for

__all__ = ["StreamingRegistrar", "register_sequence"]


def takes_warm_start(registrar: Registrar) -> bool:
    """Whether ``registrar.forward`` accepts a ``flow_init``."""
    return "flow_init" in inspect.signature(registrar.forward).parameters


class StreamingRegistrar:
    """``stream(frame)`` → the flow ``(H, W, 2)`` float32 from the reference to ``frame``.

    ``registrar``: any :class:`~usflow.baselines.base.Registrar`; ``reference``: ``(H, W)`` uint8 or float in
    [0, 1]. ``warm_start``: each frame starts from the flow of the frame before it (registrars that take a
    ``flow_init``; the first frame starts from zero). A registrar with ``encode_reference`` encodes the reference
    once. :meth:`reset` starts a new video (or restarts the warm start) without rebuilding the registrar.
    """

    def __init__(self, registrar: Registrar, reference: np.ndarray, *, warm_start: bool = True):
        if warm_start and not takes_warm_start(registrar):
            raise ValueError(f"warm_start: {type(registrar).__name__} takes no flow_init; use warm_start=False")
        self.registrar = registrar.eval()
        self.warm_start = warm_start
        self.reset(reference)

    def reset(self, reference: np.ndarray | None = None) -> None:
        """Forget the previous flow; with ``reference``, register to that frame from now on."""
        if reference is not None:
            self._reference = torch.from_numpy(as_unit_float(np.asarray(reference)[None], "reference"))[:, None]
            encode = getattr(self.registrar, "encode_reference", None)
            with torch.no_grad():
                self._features = encode(self._reference) if encode is not None else None
        self._previous: torch.Tensor | None = None

    @torch.no_grad()
    def __call__(self, frame: np.ndarray) -> np.ndarray:
        deformed = torch.from_numpy(as_unit_float(np.asarray(frame)[None], "frame"))[:, None]
        if deformed.shape != self._reference.shape:
            raise ValueError(f"frame: expected the reference's shape {tuple(self._reference.shape[-2:])}, "
                             f"got {tuple(deformed.shape[-2:])}")
        kwargs = {}
        if self.warm_start and self._previous is not None:
            kwargs["flow_init"] = self._previous
        if self._features is not None:
            flow = self.registrar.iterations(deformed, self._reference, reference_features=self._features, **kwargs)[-1]
        else:
            flow = self.registrar(deformed, self._reference, **kwargs)
        self._previous = flow
        return flow_to_numpy(flow[0]).astype(np.float32)


def register_sequence(frames: Iterable[np.ndarray] | np.ndarray, *, method: str = "uraft", checkpoint: str | None = None,
                      registrar: Registrar | None = None, reference: int = 0, warm_start: bool = True,
                      num_iters: int | None = None, progress: bool = False) -> np.ndarray:
    """Flows ``(N, H, W, 2)`` from frame ``reference`` of ``frames`` (``(N, H, W)``) to every frame, in order.

    The registrar is ``registrar`` if given, else :func:`usflow.registration.registrar_for` (``method``,
    ``checkpoint``, ``num_iters`` as in :func:`usflow.register`). ``warm_start`` as in :class:`StreamingRegistrar`
    (a registrar that takes no warm start, e.g. "identity", registers every frame from zero).
    """
    frames = np.asarray(frames)
    if frames.ndim != 3 or len(frames) < 1:
        raise ValueError(f"frames: expected (N, H, W) grayscale frames, got shape {frames.shape}")
    if not 0 <= reference < len(frames):
        raise ValueError(f"reference: expected a frame index in 0..{len(frames) - 1}, got {reference}")
    net = registrar if registrar is not None else registrar_for(method, checkpoint, num_iters)
    stream = StreamingRegistrar(net, frames[reference], warm_start=warm_start and takes_warm_start(net))
    bar = tqdm(frames, desc=f"registering {len(frames)} frames", unit="frame", disable=not progress)
    return np.stack([stream(frame) for frame in bar])

