"""Per-pair registration metrics, batched: image similarity, ground-truth error, folding, mask overlap.

The registration metrics take torch batches: images ``(B, 1, H, W)`` in [0, 1], flows ``(B, 2, H, W)``
(project convention, :mod:`usflow.flow`), masks ``(B, H, W)`` int labels; they return ``(B,)`` tensors.
:func:`zncc` compares two numpy images (thesis Eq 3.11; the scan experiment and the simulator's tests).
"""

from __future__ import annotations

import numpy as np
import torch
from pytorch_msssim import ssim as _ssim

from usflow.flow import jacobian_determinant, source_inside, warp

SSIM_WIN = 11


def ssim(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """SSIM per image (Gaussian window 11, σ 1.5, data range 1): ``(B, 1, H, W)`` × 2 → ``(B,)``."""
    if min(a.shape[-2:]) < SSIM_WIN:
        raise ValueError(f"ssim: images must be at least {SSIM_WIN} px per side, got {tuple(a.shape[-2:])}")
    return _ssim(a.float(), b.float(), data_range=1.0, size_average=False, win_size=SSIM_WIN)


def region_mean(values: torch.Tensor, region: torch.Tensor | None = None) -> torch.Tensor:
    """Mean of per-pixel ``values`` ``(B, H, W)`` per image ``(B,)`` over ``region`` ``(B, H, W)`` bool (all pixels
    if None) where they are finite; NaN where that is empty."""
    region = values.isfinite() if region is None else region & values.isfinite()
    count = region.sum(dim=(1, 2))
    total = torch.where(region, values, torch.zeros_like(values)).sum(dim=(1, 2))
    return torch.where(count > 0, total / count.clamp(min=1), torch.full_like(total, float("nan")))


def end_point_error(flow: torch.Tensor, gt: torch.Tensor, region: torch.Tensor | None = None) -> torch.Tensor:
    """Mean ‖flow − gt‖ per pair over ``region`` ``(B, H, W)`` bool (all pixels if None) where the ground truth
    is defined (not NaN); NaN if that is empty."""
    return region_mean(torch.linalg.vector_norm(flow - gt, dim=1), region)


def folding_percent(flow: torch.Tensor, region: torch.Tensor | None = None) -> torch.Tensor:
    """Percentage of pixels with non-positive Jacobian determinant, per pair, over ``region`` ``(B, H, W)`` bool
    (all pixels if None; NaN where it is empty)."""
    return region_mean((jacobian_determinant(flow) <= 0).float(), region) * 100.0


def vessel_iou(mask_reference: torch.Tensor, mask_deformed: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """IoU of the reference vessel mask warped by ``flow`` (nearest) with the deformed mask.

    Labels > 0 (vein and artery) together; NaN for a pair with no vessel in either mask.
    """
    return label_iou(warp(mask_reference[:, None].float(), flow, mode="nearest")[:, 0], mask_deformed)


def label_iou(masks: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """IoU of the vessel pixels (labels > 0) of ``masks`` and ``truth`` ``(B, H, W)``, per image; NaN where
    neither has a vessel."""
    predicted, truth = masks > 0, truth > 0
    inter = (predicted & truth).sum(dim=(1, 2)).float()
    union = (predicted | truth).sum(dim=(1, 2)).float()
    return torch.where(union > 0, inter / union.clamp(min=1), torch.full_like(union, float("nan")))


def zncc(reference: np.ndarray, target: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Zero-normalised cross-correlation (thesis Eq 3.11) of two 2-D images of one shape, in [−1, 1],
    over ``mask`` (``(H, W)`` bool) if given; 0 when either image is constant there."""
    reference = np.asarray(reference, dtype=float)
    target = np.asarray(target, dtype=float)
    if reference.shape != target.shape or reference.ndim != 2:
        raise ValueError(f"reference and target must be 2-D images of one shape, got {reference.shape} and {target.shape}")
    if mask is not None:
        reference, target = reference[mask], target[mask]
    a, b = reference - reference.mean(), target - target.mean()
    denom = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / denom) if denom > 0 else 0.0


def registration_metrics(batch: dict, flow: torch.Tensor) -> dict[str, torch.Tensor]:
    """Every metric a batch allows, per pair.

    ``batch``: ``reference``, ``deformed`` and optionally ``flow`` (ground truth), ``mask_reference``,
    ``mask_deformed`` (as produced by :class:`usflow.data.datasets.ForcePairDataset`).
    Returns ``ssim`` (reconstruction I'_d = warp(I_r, u) vs I_d), ``folding_pct``; with SIFT maps
    (``features_deformed``) ``f_ssim`` (thesis F-SSIM: SSIM of both images times I_d's map); with ground truth
    ``epe`` (pixels whose true source is inside the image) and ``epe_vessel``; with masks ``vessel_iou``.
    """
    reconstructed = warp(batch["reference"], flow)
    out = {"ssim": ssim(reconstructed, batch["deformed"]), "folding_pct": folding_percent(flow)}
    if "features_deformed" in batch:
        features = batch["features_deformed"]
        out["f_ssim"] = ssim(reconstructed * features, batch["deformed"] * features)
    if "flow" in batch:
        gt = batch["flow"]
        inside = source_inside(gt)  # tissue that entered the view has no counterpart in the reference
        out["epe"] = end_point_error(flow, gt, inside)
        if "mask_deformed" in batch:
            out["epe_vessel"] = end_point_error(flow, gt, inside & (batch["mask_deformed"] > 0))
    if "mask_reference" in batch and "mask_deformed" in batch:
        out["vessel_iou"] = vessel_iou(batch["mask_reference"], batch["mask_deformed"], flow)
    return out
