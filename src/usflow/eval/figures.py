"""Figures for registration results (thesis Fig 4.3 style) and palpation sequences."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usflow.flow import flow_to_color, warp  # noqa: E402


def registration_panel(
    reference: np.ndarray,
    deformed: np.ndarray,
    flow: np.ndarray,
    *,
    gt_flow: np.ndarray | None = None,
    title: str = "",
    quiver_step: int | None = None,
):
    """Reference / deformed / reconstructed I'_d = warp(I_r, u) / |I_d − I'_d| / flow colour (+ GT colour).

    ``reference``, ``deformed``: ``(H, W)`` in [0, 1]; flows ``(H, W, 2)``. The flow is also drawn as a
    quiver at true length on a coarse grid (``quiver_step`` px, default H/16) over the deformed image.
    Returns the Figure.
    """
    h, w = deformed.shape
    step = quiver_step or max(h // 16, 1)
    reconstructed = warp(reference.astype(np.float32), flow)
    colours = flow_to_color(flow, gt_flow) if gt_flow is not None else (flow_to_color(flow),)
    panels = [
        ("reference $I_r$", reference, "gray"),
        ("deformed $I_d$ + flow", deformed, "gray"),
        ("reconstructed $I'_d$", reconstructed, "gray"),
        ("$|I_d - I'_d|$", np.abs(deformed - reconstructed), "magma"),
        ("flow (colour)", colours[0], None),
    ]
    if gt_flow is not None:
        panels.append(("ground truth (colour, same scale)", colours[1], None))
    # every axis is off (no tick labels): a fixed layout fits, where tight_layout's text measuring costs as
    # much as drawing the figure
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 2.9), gridspec_kw=dict(
        left=0.01, right=0.99, bottom=0.02, top=0.80 if title else 0.88, wspace=0.06))
    for ax, (label, img, cmap) in zip(axes, panels):
        ax.imshow(img, cmap=cmap, vmin=0 if cmap else None, vmax=1 if cmap == "gray" else None)
        ax.set_title(label, fontsize=9)
        ax.set_axis_off()
    ys, xs = np.mgrid[step // 2 : h : step, step // 2 : w : step]
    axes[1].quiver(xs, ys, flow[ys, xs, 0], flow[ys, xs, 1], color="yellow", angles="xy", scale_units="xy", scale=1.0, width=0.005)  # true length
    if title:
        fig.suptitle(title, fontsize=10)
    return fig

