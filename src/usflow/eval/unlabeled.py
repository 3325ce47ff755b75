"""Label-free registration metrics on the consecutive frames of a real clip, where no ground truth exists.

Every metric is computed inside the imaging region (``region.png``; the whole frame without one), and where a
metric warps, only on pixels whose source x + u(x) lies inside the image and reads the region alone
(:func:`source_in_region`: what lies outside it, text and bars, is no more tissue than what lies outside the
image). Per consecutive pair (reference = frame t, deformed = frame t + 1, flow u with
``deformed(x) ≈ reference(x + u(x))``, :mod:`usflow.flow`):

* ``ncc_gain``, ``ssim_gain``: NCC and SSIM of warp(reference, u) with deformed minus those of reference itself
  (no motion), both on the same pixels, so the gain measures the flow and not a change of the pixels compared;
* ``fb_error_px``: the forward–backward round trip ‖u(x) + v(x + u(x))‖, v the swapped pair's flow
  (:func:`usflow.eval.criteria.forward_backward_error`): a flow that fits speckle disagrees with its reverse;
* ``folding_pct``: pixels of the region where x ↦ x + u(x) folds (:func:`usflow.eval.metrics.folding_percent`);
* ``ms_per_pair``: the forward registration's wall time.

Two checks whose answer is known without ground truth: ``identical_px``, the mean ‖u‖ on pairs whose frames are
exactly equal (scanners duplicate frames when they resample a clip to a display rate; the answer is zero), and
``drift_px``, how far points tracked by composing K consecutive flows (:func:`usflow.flow.compose`) end from the
direct registration of frame t + K to frame t (consistent flows chain to the direct one).

SSIM is the mean of the SSIM map (Gaussian window of :data:`usflow.eval.metrics.SSIM_WIN` px, σ 1.5, kornia) over
the region, so windows of pixels near the region's edge reach up to half a window outside it; NCC
(:func:`usflow.eval.metrics.zncc`), ‖u‖, the round trip, folding and drift use the region's pixels only.
"""

from __future__ import annotations

import time

import torch
from kornia.metrics import ssim as ssim_map
from tqdm.auto import tqdm

from usflow.eval.criteria import forward_backward_error
from usflow.eval.metrics import SSIM_WIN, end_point_error, folding_percent, region_mean, zncc
from usflow.flow import compose, source_inside, warp

__all__ = [
    "PAIR_METRICS",
    "source_in_region",
    "masked_ncc",
    "masked_ssim",
    "photometric_gains",
    "gains_on",
    "mean_motion",
    "extend_chain",
    "chain_drift",
    "evaluate_unlabeled_sequence",
]

# the per-pair lists of evaluate_unlabeled_sequence, in order; "identical_px" (one per identical pair) and
# "drift_px" (one per chain window) follow them
PAIR_METRICS = ("ncc_gain", "ssim_gain", "fb_error_px", "folding_pct", "ms_per_pair")


def source_in_region(flow: torch.Tensor, region: torch.Tensor) -> torch.Tensor:
    """Pixels ``(B, H, W)`` bool whose source x + u(x) under ``flow`` ``(B, 2, H, W)`` is inside the image and where
    the bilinear warp reads pixels of ``region`` ``(B, H, W)`` bool only."""
    return source_inside(flow) & (warp(region[:, None].float(), flow)[:, 0] > 1 - 1e-4)


def masked_ncc(a: torch.Tensor, b: torch.Tensor, region: torch.Tensor) -> torch.Tensor:
    """Zero-normalised cross-correlation of images ``(B, 1, H, W)`` over ``region`` ``(B, H, W)`` bool, per image
    ``(B,)`` (:func:`usflow.eval.metrics.zncc`; NaN where the region is empty)."""
    values = [zncc(x[0].numpy(), y[0].numpy(), m.numpy()) if m.any() else float("nan")
              for x, y, m in zip(a.detach().cpu().float(), b.detach().cpu().float(), region.cpu())]
    return torch.tensor(values, dtype=torch.float32)


def masked_ssim(a: torch.Tensor, b: torch.Tensor, region: torch.Tensor) -> torch.Tensor:
    """SSIM of images ``(B, 1, H, W)`` in [0, 1], its map (Gaussian window :data:`~usflow.eval.metrics.SSIM_WIN`,
    σ 1.5, reflected borders) averaged over ``region`` ``(B, H, W)`` bool, per image ``(B,)``; NaN where it is empty."""
    return region_mean(ssim_map(a.float(), b.float(), SSIM_WIN, max_val=1.0, padding="same")[:, 0], region)


def photometric_gains(
    reference: torch.Tensor, deformed: torch.Tensor, flow: torch.Tensor, region: torch.Tensor
) -> dict[str, torch.Tensor]:
    """What ``flow`` ``(B, 2, H, W)`` adds to the similarity of ``reference`` and ``deformed`` ``(B, 1, H, W)``:
    ``ncc_gain`` and ``ssim_gain`` ``(B,)``, the similarity of warp(reference, flow) with deformed minus that of
    reference with deformed, both over the pixels of ``region`` ``(B, H, W)`` bool whose source lies in it
    (:func:`source_in_region`)."""
    return gains_on(reference, deformed, flow, region & source_in_region(flow, region))


def gains_on(reference: torch.Tensor, deformed: torch.Tensor, flow: torch.Tensor, pixels: torch.Tensor) -> dict[str, torch.Tensor]:
    """:func:`photometric_gains` on given ``pixels`` ``(B, H, W)`` bool (those of the region whose source lies in it,
    when the caller has them already)."""
    warped = warp(reference, flow)
    return {
        "ncc_gain": masked_ncc(warped, deformed, pixels) - masked_ncc(reference, deformed, pixels),
        "ssim_gain": masked_ssim(warped, deformed, pixels) - masked_ssim(reference, deformed, pixels),
    }


def mean_motion(flow: torch.Tensor, region: torch.Tensor) -> torch.Tensor:
    """Mean ‖u‖ px of ``flow`` ``(B, 2, H, W)`` over ``region`` ``(B, H, W)`` bool, per pair ``(B,)``."""
    return region_mean(torch.linalg.vector_norm(flow, dim=1), region)


def extend_chain(chained: torch.Tensor, defined: torch.Tensor, step: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """One more registration on a chain: ``chained`` ``(B, 2, H, W)`` registers frame t onto frame s (defined
    where ``defined`` ``(B, H, W)`` bool), ``step`` frame t + 1 onto frame t; returns the flow of frame t + 1 onto
    frame s (:func:`usflow.flow.compose`) and where it is defined: where the step reads the chain where it is
    defined (:func:`source_in_region`). Start from a zero flow, defined on the imaging region."""
    return compose(chained, step), source_in_region(step, defined)


def chain_drift(chained: torch.Tensor, defined: torch.Tensor, direct: torch.Tensor, region: torch.Tensor) -> torch.Tensor:
    """Mean ‖chained − direct‖ px per pair ``(B,)`` over ``region`` ``(B, H, W)`` bool where both flows
    ``(B, 2, H, W)`` are defined: ``defined`` (the chain's, :func:`extend_chain`) and the direct flow's source in
    the region (:func:`source_in_region`); NaN where none is."""
    return end_point_error(chained, direct, region & defined & source_in_region(direct, region))


@torch.no_grad()
def evaluate_unlabeled_sequence(
    registrar,
    frames: torch.Tensor,
    region: torch.Tensor | None = None,
    *,
    chain_length: int = 10,
    progress: str | None = None,
) -> dict[str, list[float]]:
    """The label-free metrics of ``registrar`` (``registrar(deformed, reference)`` ``(1, 1, H, W)`` × 2 →
    ``(1, 2, H, W)``) on the consecutive pairs of ``frames`` ``(T, 1, H, W)`` float in [0, 1], inside ``region``
    ``(H, W)`` bool (the whole frame if None).

    Returns per-pair lists ``(T − 1,)`` of :data:`PAIR_METRICS`, then ``identical_px``: one value per pair whose
    frames are exactly equal, and ``drift_px``: one value per window of ``chain_length`` frames starting every
    ``chain_length`` frames (frame 0 → K, K → 2K, ...; none when the clip is shorter than a window). ``progress``:
    the label of a tqdm bar over the pairs (None: no bar).
    """
    if frames.ndim != 4 or frames.shape[1] != 1 or frames.shape[0] < 2:
        raise ValueError(f"frames: expected at least two frames (T, 1, H, W), got {tuple(frames.shape)}")
    if region is not None and tuple(region.shape) != tuple(frames.shape[-2:]):
        raise ValueError(f"region: expected a mask of the frames' size {tuple(frames.shape[-2:])}, got {tuple(region.shape)}")
    if chain_length < 2:
        raise ValueError(f"chain_length: expected at least 2 frames (1 compares a flow with itself), got {chain_length}")
    region = (torch.ones(frames.shape[-2:], dtype=torch.bool) if region is None else region.bool())[None]
    values: dict[str, list[float]] = {key: [] for key in (*PAIR_METRICS, "identical_px", "drift_px")}
    for t in tqdm(range(len(frames) - 1), desc=progress, disable=progress is None, leave=False):
        reference, deformed = frames[t : t + 1], frames[t + 1 : t + 2]
        start = time.perf_counter()
        forward = registrar(deformed, reference)
        values["ms_per_pair"].append(1000 * (time.perf_counter() - start))
        compared = region & source_in_region(forward, region)  # the pixels whose source lies in the region
        for key, v in gains_on(reference, deformed, forward, compared).items():
            values[key].append(float(v))
        backward = registrar(reference, deformed)
        values["fb_error_px"].append(float(forward_backward_error(forward, backward, compared)))
        values["folding_pct"].append(float(folding_percent(forward, region)))
        if torch.equal(reference, deformed):
            values["identical_px"].append(float(mean_motion(forward, region)))
        if t % chain_length == 0:  # a window starts at frame t
            chained, defined = torch.zeros_like(forward), region
        chained, defined = extend_chain(chained, defined, forward)
        if (t + 1) % chain_length == 0:  # frame t + 1 ends it
            direct = registrar(deformed, frames[t + 1 - chain_length : t + 2 - chain_length])
            values["drift_px"].append(float(chain_drift(chained, defined, direct, region)))
    return values
