"""Needle-tip tracking by registration (thesis 4.4.3): a tip annotated in one frame is moved through the flow to a
frame ``gap`` frames later, and its distance to the true tip there is the needle-tip error (NTE).

With ``u = register(reference=I_later, deformed=I_annotated)`` the project convention gives
``I_annotated(x) ≈ I_later(x + u(x))``: what frame ``t`` shows at ``x`` is at ``x + u(x)`` in frame ``t + gap``, so
the tip moves to ``tip + u(tip)`` (:func:`propagate_points`).
"""

from __future__ import annotations

import time

import numpy as np
import torch
from scipy.ndimage import map_coordinates

from usflow.baselines.base import Registrar
from usflow.flow import flow_to_numpy
from usflow.streaming import image_batch, takes_warm_start

__all__ = ["propagate_points", "tip_pairs", "needle_tip_errors"]


def propagate_points(points: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """``points`` ``(K, 2)`` x, y px moved by ``flow`` ``(H, W, 2)`` sampled bilinearly at them: ``p + u(p)``
    (border values outside the image)."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    coords = [points[:, 1], points[:, 0]]  # row, column
    u = np.stack([map_coordinates(flow[..., c].astype(np.float64), coords, order=1, mode="nearest") for c in range(2)], axis=-1)
    return points + u


def tip_pairs(tips: np.ndarray, gap: int) -> list[int]:
    """Rows ``t`` of ``tips`` ``(N, 2)`` (NaN where not annotated) with a tip at ``t`` and at ``t + gap``."""
    if gap < 1:
        raise ValueError(f"gap: expected >= 1 frame, got {gap}")
    known = np.isfinite(tips).all(axis=1)
    return [t for t in range(len(tips) - gap) if known[t] and known[t + gap]]


@torch.no_grad()
def needle_tip_errors(frames: np.ndarray, tips: np.ndarray, registrar: Registrar, *, gap: int = 5,
                      warm_start: bool = False) -> dict[str, np.ndarray]:
    """The NTE of every annotated pair ``(t, t + gap)`` of one sequence.

    ``frames`` ``(N, H, W)`` uint8; ``tips`` ``(N, 2)`` x, y px, NaN where not annotated. ``warm_start``: each pair
    starts from the flow of the pair one frame earlier (the previous flow map), when that pair was registered.
    Returns ``frame`` (t), ``nte`` (px), ``nte_unregistered`` (``|tip_t − tip_{t+gap}|``) and ``seconds`` per pair."""
    if warm_start and not takes_warm_start(registrar):
        raise ValueError(f"warm_start: {type(registrar).__name__} takes no flow_init")
    registrar = registrar.eval()
    out = {"frame": [], "nte": [], "nte_unregistered": [], "seconds": []}
    previous: tuple[int, torch.Tensor] | None = None
    for t in tip_pairs(tips, gap):
        kwargs = {"flow_init": previous[1]} if warm_start and previous is not None and previous[0] == t - 1 else {}
        start = time.perf_counter()
        flow = registrar(image_batch(frames[t]), image_batch(frames[t + gap]), **kwargs)
        out["seconds"].append(time.perf_counter() - start)
        previous = (t, flow)
        moved = propagate_points(tips[t], flow_to_numpy(flow[0]))[0]
        out["frame"].append(t)
        out["nte"].append(float(np.linalg.norm(moved - tips[t + gap])))
        out["nte_unregistered"].append(float(np.linalg.norm(tips[t] - tips[t + gap])))
    return {k: np.asarray(v) for k, v in out.items()}
