"""The unsupervised selection criterion: how settings, checkpoints and stages are chosen where no ground truth exists.

    selection_score = photometric_gain − LAMBDA_FB · forward_backward_error_px − LAMBDA_FOLD · folding_pct

* ``photometric_gain`` = SSIM(warp(I_r, u), I_d) − SSIM(I_r, I_d): what the flow adds to the reconstruction of
  the deformed image over no registration (:func:`usflow.eval.metrics.ssim`);
* ``forward_backward_error_px`` = mean over pixels of ‖u(x) + v(x + u(x))‖, with ``v`` the flow of the swapped
  pair (``I_r`` registered onto ``I_d``), where the source x + u(x) lies inside the image: a flow that fits
  speckle rather than tissue does not agree with the registration in the other direction;
* ``folding_pct``: the percentage of pixels where x ↦ x + u(x) folds (:func:`usflow.eval.metrics.folding_percent`).

Every term exists on real data. The weights :data:`LAMBDA_FB` (0.02 per px: 1 px of inconsistency costs
0.02 of SSIM gain) and :data:`LAMBDA_FOLD` (0.01 per %) were fixed in code before any tuning; they must
not be changed to fit a benchmark, or the criterion becomes one more choice made on ground truth.
Images ``(B, 1, H, W)`` in [0, 1], flows ``(B, 2, H, W)`` (:mod:`usflow.flow`); per-pair values ``(B,)``.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch

from usflow.eval.metrics import end_point_error, folding_percent, ssim
from usflow.flow import compose, source_inside, warp

LAMBDA_FB = 0.02  # per px of forward-backward error; fixed before any tuning, not to be fitted to a benchmark
LAMBDA_FOLD = 0.01  # per % of folding pixels; fixed before any tuning, not to be fitted to a benchmark


def warped_similarity(reference: torch.Tensor, deformed: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """SSIM(warp(reference, flow), deformed) per pair ``(B,)``: how well ``flow`` ``(B, 2, H, W)`` explains the
    images ``(B, 1, H, W)``, with no ground truth (flows of one pair compare by it directly)."""
    return ssim(warp(reference, flow), deformed)


def photometric_gain(reference: torch.Tensor, deformed: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """:func:`warped_similarity` − SSIM(reference, deformed), per pair ``(B,)``."""
    return warped_similarity(reference, deformed, flow) - ssim(reference, deformed)


def forward_backward_error(forward: torch.Tensor, backward: torch.Tensor, region: torch.Tensor | None = None) -> torch.Tensor:
    """Mean ‖u(x) + v(x + u(x))‖ px per pair ``(B,)``, over the pixels whose source x + u(x) is inside the image
    (and that lie in ``region`` ``(B, H, W)`` bool, e.g. the imaging region, when given; NaN if none): ``forward``
    u registers the pair, ``backward`` v the swapped pair; 0 when v inverts u."""
    if forward.ndim != 4 or forward.shape[1] != 2 or forward.shape != backward.shape:
        raise ValueError(f"forward, backward: expected two flows (B, 2, H, W) of one shape, got "
                         f"{tuple(forward.shape)} and {tuple(backward.shape)}")
    round_trip = compose(backward, forward)  # u(x) + v(x + u(x)): where x lands after going there and back
    inside = source_inside(forward)
    return end_point_error(round_trip, torch.zeros_like(round_trip), inside if region is None else inside & region)


def selection_terms(
    reference: torch.Tensor, deformed: torch.Tensor, forward: torch.Tensor, backward: torch.Tensor
) -> dict[str, torch.Tensor]:
    """The criterion and its terms per pair ``(B,)``: ``photometric_gain``, ``fb_error_px``, ``folding_pct``
    and ``selection_score``; ``forward`` registers ``deformed`` onto ``reference``, ``backward`` the reverse."""
    if reference.ndim != 4 or reference.shape[1] != 1 or reference.shape != deformed.shape:
        raise ValueError(f"reference, deformed: expected two images (B, 1, H, W) of one shape, got "
                         f"{tuple(reference.shape)} and {tuple(deformed.shape)}")
    if forward.shape[0] != reference.shape[0] or forward.shape[-2:] != reference.shape[-2:]:
        raise ValueError(f"forward: expected a flow {(reference.shape[0], 2, *reference.shape[-2:])}, got {tuple(forward.shape)}")
    gain = photometric_gain(reference, deformed, forward)
    fb = forward_backward_error(forward, backward)
    folding = folding_percent(forward)
    score = gain - LAMBDA_FB * fb - LAMBDA_FOLD * folding
    return {"photometric_gain": gain, "fb_error_px": fb, "folding_pct": folding, "selection_score": score}


@torch.no_grad()
def score_registrar(registrar, pairs: Iterable[dict], forward_flows: Iterable[torch.Tensor] | None = None) -> dict[str, list[float]]:
    """Per-pair :func:`selection_terms` of ``registrar`` (``registrar(deformed, reference) → (B, 2, H, W)``) over
    ``pairs``, batches with ``reference`` and ``deformed`` ``(B, 1, H, W)``: the pair and the swapped pair are
    registered, unless ``forward_flows`` (one ``(B, 2, H, W)`` per batch) already holds the pair's flows. Returns
    lists aligned with the batches' pairs; the setting's score is their mean."""
    pairs = list(pairs)
    forwards = [None] * len(pairs) if forward_flows is None else list(forward_flows)
    if len(forwards) != len(pairs):
        raise ValueError(f"forward_flows: expected one flow batch per pair batch ({len(pairs)}), got {len(forwards)}")
    values: dict[str, list[float]] = {}
    for batch, forward in zip(pairs, forwards):
        reference, deformed = batch["reference"], batch["deformed"]
        forward = registrar(deformed, reference) if forward is None else forward
        terms = selection_terms(reference, deformed, forward, registrar(reference, deformed))
        for key, v in terms.items():
            values.setdefault(key, []).extend(v.tolist())
    return values
