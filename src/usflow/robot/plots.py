"""Figures of the scan experiment (matplotlib, Agg backend): force box plots (thesis Fig 3.4),
pose and force traces, the path over the surface, example frames (Fig 3.3) and ZNCC along the path."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from usflow.result_files import save_figure  # noqa: E402
from usflow.robot.imaging import ImagingResult  # noqa: E402
from usflow.robot.loop import ScanLog  # noqa: E402
from usflow.robot.surfaces import Surface  # noqa: E402
from usflow.robot.trajectories import Trajectory  # noqa: E402

__all__ = ["force_boxplots", "traces", "path_over_surface", "example_frames", "zncc_along_path"]

_AXES = ("x", "y", "z")


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    save_figure(fig, path)


def force_boxplots(forces: dict[str, np.ndarray], path: Path, desired: float = 8.0) -> None:
    """Fig 3.4: one panel per force axis, one box per run; ``forces`` maps a label to ``(n, 3)`` N."""
    fig, axes = plt.subplots(1, 3, figsize=(4 + 1.4 * len(forces), 3.8))
    targets = (0.0, -desired, 0.0)
    for k, ax in enumerate(axes):
        ax.boxplot([f[:, k] for f in forces.values()], showfliers=False)
        ax.set_xticks(range(1, len(forces) + 1), list(forces), rotation=35, ha="right", fontsize=8)
        ax.axhline(targets[k], color="tab:red", lw=0.8, ls="--")
        ax.set_title(f"f_{_AXES[k]} (desired {targets[k]:+.0f} N)")
        ax.set_ylabel("N")
    _save(fig, path)


def traces(log: ScanLog, surface: Surface, path: Path, start_s: float = 0.0) -> None:
    """Position tracking error (mm, base axes), tilt from the true surface normal (°) and F/T forces (N) over time."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for k, c in enumerate(("tab:blue", "tab:orange", "tab:green")):
        axes[0].plot(log.t_s, 1e3 * (log.position[:, k] - log.reference[:, k]), color=c, label=f"{_AXES[k]}")
        axes[2].plot(log.t_s, log.wrench[:, k], color=c, lw=0.6, label=f"f_{_AXES[k]}")
    axes[0].set_ylabel("p − p_ref mm")
    axes[0].legend(fontsize=8, ncol=3)
    y_axis = Rotation.from_quat(log.quaternion).as_matrix()[:, :, 1]
    _, normal = surface.penetration(log.position)
    axes[1].plot(log.t_s, np.degrees(np.arccos(np.clip(np.sum(y_axis * normal, axis=1), -1, 1))))
    axes[1].set_ylabel("tilt from normal °")
    axes[2].set_ylabel("F/T force N")
    axes[2].legend(fontsize=8, ncol=3)
    axes[2].set_xlabel("time s")
    for ax in axes:
        ax.axvline(start_s, color="grey", lw=0.8, ls=":")
    _save(fig, path)


def path_over_surface(surface: Surface, trajectory: Trajectory, paths: dict[str, np.ndarray], samples: np.ndarray,
                      path: Path) -> None:
    """Top view: surface height (colour), the source's samples, the reference poses and the probe paths ``(n, 3)``."""
    h = surface.half_extent
    u, v = np.linspace(-h[0], h[0], 120), np.linspace(-h[1], h[1], 120)
    uu, vv = np.meshgrid(u, v, indexing="xy")
    height = surface.height(np.stack((uu, vv), axis=-1))
    o = surface.origin
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    im = ax.imshow(1e3 * height, extent=1e3 * np.array([o[0] - h[0], o[0] + h[0], o[1] - h[1], o[1] + h[1]]),
                   origin="lower", cmap="Greys_r", alpha=0.8)
    fig.colorbar(im, ax=ax, label="surface height mm")
    if len(samples):
        ax.scatter(1e3 * samples[:, 0], 1e3 * samples[:, 1], s=2 if len(samples) > 200 else 14, c="tab:cyan",
                   label="source samples")
    ax.plot(1e3 * trajectory.positions[:, 0], 1e3 * trajectory.positions[:, 1], "o--", color="k", ms=4, label="P_0 … P_T")
    for label, p in paths.items():
        still = np.ptp(p[:, :2], axis=0).max() < 1e-3  # a probe held in place: mark it
        ax.plot(1e3 * p[:, 0], 1e3 * p[:, 1], lw=1.2, marker="*" if still else None, ms=10, label=label)
    ax.set_xlabel("base x mm")
    ax.set_ylabel("base y mm")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"{surface.name}: path over the surface")
    _save(fig, path)


def example_frames(examples: dict, path: Path) -> None:
    """Fig 3.3: the worst- and best-coupled frames of a scan next to their well-coupled references."""
    fig, axes = plt.subplots(2, 2, figsize=(6, 6))
    for ax, key in zip(axes.ravel(), ("worst", "worst_reference", "best", "best_reference")):
        ax.imshow(examples[key], cmap="gray", vmin=0, vmax=1)
        ax.set_title(key.replace("_", " "), fontsize=9)
        ax.axis("off")
    _save(fig, path)


def zncc_along_path(frames: dict[str, ImagingResult], path: Path) -> None:
    """ZNCC of every frame against its probe position (mm along the path), one line per run."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for label, f in frames.items():
        ax.plot(f.probe_x_mm, f.zncc, ".-", ms=3, lw=0.8, label=f"{label} ({f.zncc.mean():.3f})")
    ax.set_xlabel("probe position along the path mm")
    ax.set_ylabel("ZNCC")
    ax.legend(fontsize=8)
    _save(fig, path)
