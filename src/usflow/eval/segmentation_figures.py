"""Figures of vessel segmentation (thesis Section 5.3.2): predicted masks over the image, one panel per training
set (Fig 5.8), and vessel IoU per probe-force bin, one line per training set (Table 5.1 at a glance: where synthetic
images at new forces help, at the high forces the real 2 N / 10 N pairs never show).

Masks are drawn as :func:`label_overlay` tints of the grayscale image (vein or vessel blue, artery red), the same
overlay as the training task's TensorBoard panel.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from usflow.result_files import save_figure  # noqa: E402
from usflow.eval.segmentation import SEGMENTATION_COLUMNS, vessel_iou  # noqa: E402
from usflow.eval.segmentation_table import BIN_NAMES  # noqa: E402

__all__ = ["CLASS_COLOURS", "OVERLAY_OPACITY", "label_overlay", "prediction_figure", "iou_by_force_figure"]

# overlay colour (RGB) of each class index 1, 2, ... (vein or vessel: blue; artery: red)
CLASS_COLOURS = ((0.2, 0.5, 1.0), (1.0, 0.25, 0.2))
OVERLAY_OPACITY = 0.5


def label_overlay(rgb: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """An RGB image ``(3, H, W)`` in [0, 1] with class indices ``(H, W)`` > 0 tinted by :data:`CLASS_COLOURS`."""
    out = rgb
    for k, colour in enumerate(CLASS_COLOURS, start=1):
        tint = torch.tensor(colour, dtype=rgb.dtype, device=rgb.device).view(3, 1, 1)
        out = torch.where(labels == k, (1 - OVERLAY_OPACITY) * rgb + OVERLAY_OPACITY * tint, out)
    return out


def prediction_figure(image: np.ndarray, truth: np.ndarray, predictions: Mapping[str, np.ndarray], path: str | Path,
                      title: str | None = None) -> None:
    """Fig 5.8: ``image`` ``(H, W)`` in [0, 1] | the true mask over it | each named prediction over it, titled with
    its vessel IoU against ``truth`` (:func:`~usflow.eval.segmentation.vessel_iou`). ``truth`` and the predictions:
    integer labels ``(H, W)`` (0 background, 1 vein or vessel, 2 artery). Saved as PNG at ``path``."""
    image = np.array(image, dtype=np.float32)  # copies: torch wants writable arrays
    truth = torch.from_numpy(np.array(truth))
    if image.ndim != 2 or tuple(truth.shape) != image.shape:
        raise ValueError(f"image, truth: expected an image (H, W) and labels of its shape, got {image.shape} and "
                         f"{tuple(truth.shape)}")
    grey = torch.from_numpy(image).clamp(0, 1).expand(3, -1, -1)
    panels = [("image", grey), ("true mask", label_overlay(grey, truth))]
    for name, labels in predictions.items():
        labels = torch.from_numpy(np.array(labels))
        iou = float(vessel_iou(labels[None], truth[None])[0])
        panels.append((f"{name}: IoU {iou:.3f}", label_overlay(grey, labels)))
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 2.9))
    for ax, (label, rgb) in zip(axes, panels):
        ax.imshow(rgb.permute(1, 2, 0).numpy())
        ax.set_title(label, fontsize=9)
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def iou_by_force_figure(table_rows: Sequence[dict], path: str | Path) -> None:
    """Vessel IoU per force bin (:data:`~usflow.eval.segmentation_table.BIN_NAMES`), one line per training set with
    error bars of ± std over seeds, from :func:`~usflow.eval.segmentation_table.table51` rows. Saved as PNG at
    ``path``."""
    curves: dict[str, dict[str, dict]] = {}  # training set → force bin → row
    for row in table_rows:
        if row["pair_set"] in BIN_NAMES:
            curves.setdefault(row["method"], {})[row["pair_set"]] = row
    fig, ax = plt.subplots(figsize=(6, 4))
    dodge = 0.08  # lines side by side, so that error bars do not hide each other
    for k, (name, by_bin) in enumerate(curves.items()):
        picked = [(i, by_bin[b]) for i, b in enumerate(BIN_NAMES) if b in by_bin]
        x = np.array([i for i, _ in picked]) + (k - (len(curves) - 1) / 2) * dodge
        means = [r.get("vessel_iou", np.nan) for _, r in picked]
        stds = [r.get("vessel_iou_std", 0.0) for _, r in picked]
        n_seeds = picked[0][1].get("n_seeds", 1)
        ax.errorbar(x, means, yerr=stds, fmt="o-", lw=1.5, ms=4, capsize=3,
                    label=f"{name} ({n_seeds} seed{'s' * (n_seeds != 1)})")
    ax.set_xticks(range(len(BIN_NAMES)), BIN_NAMES)
    ax.set(xlabel="probe force", ylabel=SEGMENTATION_COLUMNS["vessel_iou"][0],
           title="vessel IoU by force (mean ± std over seeds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
