"""Metrics and tables of force-conditioned synthesis (thesis Section 5.3.1): SSIM, PSNR and vessel IoU of generated
images and masks against the real ones at the same forces, per evaluation force over locations.

Tables: one per metric, a row per method and a column per evaluation force (2, 4, …, 22 N in the thesis); a
location contributes to a force column with its frame nearest that force (within a tolerance), generated at that
frame's own force.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import torch
from torchmetrics.functional.image import peak_signal_noise_ratio

from usflow.data.datasets import nearest_frame
from usflow.eval.metrics import label_iou, ssim
from usflow.eval.tables import format_cell
from usflow.result_files import write_csv_atomic, write_text_atomic

__all__ = ["SYNTHESIS_COLUMNS", "psnr", "synthesis_metrics", "force_columns", "write_force_tables"]

PSNR_CEILING_DB = 10 * math.log10(12 * 255**2)  # 58.9 dB: an error no larger than 8-bit rounding
# column → (header, format), as usflow.eval.tables
SYNTHESIS_COLUMNS = {
    "ssim": ("SSIM", "{:.3f}"),
    "psnr": ("PSNR dB", "{:.2f}"),
    "vessel_iou": ("vessel IoU", "{:.3f}"),
}


def psnr(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """PSNR in dB per image (data range 1): ``(N, 1, H, W)`` × 2 → ``(N,)``. The error is floored at the variance
    of 8-bit rounding (``(1/255)² / 12``), so identical images (the reference at its own force) read the 8-bit
    ceiling :data:`PSNR_CEILING_DB` instead of an infinity or a float-rounding artefact."""
    value = peak_signal_noise_ratio(a.float(), b.float(), data_range=1.0, reduction="none", dim=(1, 2, 3))
    return value.clamp(max=PSNR_CEILING_DB)


def synthesis_metrics(synthesis, images: torch.Tensor, masks: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """A :class:`~usflow.synthesis.location.Synthesis` against the real ``images`` ``(N, 1, H, W)`` (and ``masks``
    ``(N, H, W)``) at the same forces → ``ssim``, ``psnr`` and, with both masks, ``vessel_iou`` (vessel labels
    together; NaN where neither mask has a vessel), each ``(N,)``."""
    generated = synthesis.images.to(images.device)
    if generated.shape != images.shape:
        raise ValueError(f"images: expected the generated shape {tuple(generated.shape)}, got {tuple(images.shape)}")
    out = {"ssim": ssim(generated, images), "psnr": psnr(generated, images)}
    if masks is not None and synthesis.masks is not None:
        out["vessel_iou"] = label_iou(synthesis.masks.to(masks.device), masks)
    return out


def force_columns(forces: np.ndarray, targets: Sequence[float], tolerance_n: float) -> dict[float, int]:
    """Evaluation force → the row of ``forces`` ``(T,)`` nearest it, for the targets with a frame within tolerance."""
    rows = {float(target): nearest_frame(forces, target, tolerance_n) for target in targets}
    return {target: row for target, row in rows.items() if row is not None}


def write_force_tables(values: Mapping[str, Mapping[float, Mapping[str, list[float]]]], out_dir: str | Path,
                       stem: str = "synthesis", *, highlight: tuple[float, float] | None = None) -> tuple[Path, Path]:
    """``values[method][force][metric]``: per-location lists → ``<stem>.md`` (one table per metric: mean over
    locations per force, and the mean over ``highlight`` = (low, high) N when given) and ``<stem>.csv`` (method,
    force_n, metric, mean, std, n_locations). Returns both paths."""
    out_dir = Path(out_dir)
    methods = list(values)
    forces = sorted({f for by_force in values.values() for f in by_force})
    csv_rows = []
    for method in methods:
        for force in forces:
            for metric, v in values[method].get(force, {}).items():
                v = np.asarray(v, dtype=float)
                csv_rows.append([method, force, metric, *_mean_std(v), int(np.isfinite(v).sum())])
    csv_path = write_csv_atomic(out_dir / f"{stem}.csv", ["method", "force_n", "metric", "mean", "std", "n_locations"], csv_rows)
    lines = []
    for metric, (header, fmt) in SYNTHESIS_COLUMNS.items():
        if not any(metric in by_metric for m in methods for by_metric in values[m].values()):
            continue
        extra = [f"mean {highlight[0]:g}–{highlight[1]:g} N"] if highlight else []
        cols = ["method", *[f"{f:g} N" for f in forces], *extra]
        lines += [f"**{header}**", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for method in methods:
            means = [_mean_std(np.asarray(values[method].get(f, {}).get(metric, []), dtype=float))[0] for f in forces]
            cells = [format_cell(m, fmt) for m in means]
            if highlight:
                band = [m for f, m in zip(forces, means) if highlight[0] <= f <= highlight[1] and np.isfinite(m)]
                cells.append(format_cell(float(np.mean(band)) if band else float("nan"), fmt))
            lines.append("| " + " | ".join([method, *cells]) + " |")
        lines.append("")
    md_path = write_text_atomic(out_dir / f"{stem}.md", "\n".join(lines))
    return md_path, csv_path


def _mean_std(v: np.ndarray) -> tuple[float, float]:
    v = v[np.isfinite(v)]
    return (float(v.mean()), float(v.std())) if v.size else (float("nan"), float("nan"))
