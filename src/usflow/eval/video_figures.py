"""Figures and videos of the video applications: respiratory displacement and spectra (thesis Fig 4.8), image strips,
and side-by-side mp4 files (OpenCV)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usflow.eval.respiratory import Spectrum  # noqa: E402
from usflow.result_files import save_figure, write_atomic  # noqa: E402

__all__ = ["respiratory_figure", "image_strip", "write_side_by_side_video"]


def respiratory_figure(time_s: np.ndarray, before: np.ndarray, after: Mapping[str, np.ndarray],
                       spectra: Mapping[str, Spectrum], true_rate_bpm: float | None, *, title: str = ""):
    """Two panels: (a) mean displacement per frame before and after each method's compensation (``before`` (T,),
    ``after[method]`` (T,), px), (b) each method's spectrum of the tracked motion, its peak marked, the true rate
    dashed. Returns the Figure."""
    fig, (ax_d, ax_s) = plt.subplots(1, 2, figsize=(12, 4))
    ax_d.plot(time_s, before, color="k", lw=1.5, label="before compensation")
    for name, values in after.items():
        ax_d.plot(time_s, values, lw=1, label=f"after: {name}")
    ax_d.set(xlabel="time (s)", ylabel="mean displacement (px)", title="displacement to the first frame")
    ax_d.legend(fontsize=7)
    for name, spec in spectra.items():
        power = spec.power / max(spec.power.max(), 1e-12)
        line, = ax_s.plot(spec.freqs_bpm, power, lw=1, label=f"{name}: {spec.rate_bpm:.1f}/min")
        ax_s.plot([spec.rate_bpm], [np.interp(spec.rate_bpm, spec.freqs_bpm, power)], "o", color=line.get_color())
    if true_rate_bpm is not None:
        ax_s.axvline(true_rate_bpm, color="k", ls="--", lw=1, label=f"true: {true_rate_bpm:.1f}/min")
    ax_s.set(xlim=(0, 60), xlabel="breaths per minute", ylabel="power (normalised)", title="spectrum of the tracked motion")
    ax_s.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def image_strip(rows: Mapping[str, np.ndarray], labels: Sequence[str], out_path: str | Path, *, n_columns: int = 6) -> Path:
    """A PNG grid: one row per entry of ``rows`` (``(T, H, W)`` uint8 or [0, 1] frames, e.g. original and
    compensated), ``n_columns`` evenly spaced frames, each titled with its entry of ``labels`` (T strings: a time,
    a force)."""
    names = list(rows)
    t = len(next(iter(rows.values())))
    picks = np.linspace(0, t - 1, min(n_columns, t)).round().astype(int)
    fig, axes = plt.subplots(len(names), len(picks), figsize=(2 * len(picks), 2.1 * len(names)), squeeze=False)
    for r, name in enumerate(names):
        for c, i in enumerate(picks):
            ax = axes[r, c]
            ax.imshow(rows[name][i], cmap="gray", vmin=0, vmax=255 if rows[name].dtype == np.uint8 else 1)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(labels[i], fontsize=8)
        axes[r, 0].set_ylabel(name, fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out_path, dpi=100)


def write_side_by_side_video(panels: Mapping[str, np.ndarray], out_path: str | Path, *, fps: float) -> Path:
    """An mp4 (OpenCV, ``mp4v``) with the ``(T, H, W)`` uint8 sequences of ``panels`` side by side, each labelled."""
    names = list(panels)
    t, h, w = panels[names[0]].shape

    def write(partial: Path) -> None:
        writer = cv2.VideoWriter(str(partial), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w * len(names), h), isColor=False)
        if not writer.isOpened():
            raise RuntimeError(f"{out_path}: OpenCV could not open an mp4 writer (codec mp4v)")
        try:
            for i in range(t):
                frame = np.concatenate([np.asarray(panels[n][i], np.uint8) for n in names], axis=1)
                for k, name in enumerate(names):
                    cv2.putText(frame, name, (k * w + 4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, 255, 1, cv2.LINE_AA)
                writer.write(frame)
        finally:
            writer.release()

    return write_atomic(out_path, write)
