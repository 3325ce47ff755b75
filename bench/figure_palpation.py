"""Figure of one simulated palpation (2 → 22 N): B-mode with vessel contours, and the ground-truth flow.

    .venv/bin/python bench/figure_palpation.py [--seed 9] [--out docs/figures/palpation_sequence.png]

Top row: B-mode at 2, ~10 and 22 N with the vein (cyan) and artery (red) lumen contours. Bottom row: the
ground-truth flow from the 2 N reference (usflow.flow.flow_to_color, one colour scale for all three); arrows
every 16 pixels at half length point from each pixel to where its tissue was at 2 N; hatched where that is
outside the reference image (tissue pushed up from below).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usflow.flow import flow_to_color  # noqa: E402
from usflow.sim import simulate_palpation  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=9)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/palpation_sequence.png"))
    args = parser.parse_args()
    seq = simulate_palpation(args.seed, n_frames=21)
    forces = np.array([f.force_n for f in seq.frames])
    frames = [seq.frames[0], seq.frames[int(np.argmin(np.abs(forces - 10.0)))], seq.frames[-1]]
    colours = flow_to_color(*(f.flow for f in frames))
    fov, px, n = seq.config.field_of_view_mm, seq.config.pixel_spacing_mm, seq.config.image_size
    extent = (-fov / 2, fov / 2, fov, 0.0)  # lateral (mm) left to right, depth (mm) top to bottom
    centres = (np.arange(n) + 0.5) * px
    lateral, depth = np.meshgrid(centres - fov / 2, centres)
    fig, axes = plt.subplots(2, 3, figsize=(12, 8.4), constrained_layout=True)
    vein0 = (frames[0].mask == 1).sum()
    for col, (frame, colour) in enumerate(zip(frames, colours)):
        ax = axes[0, col]
        ax.imshow(frame.image, cmap="gray", vmin=0, vmax=255, extent=extent)
        for label, c in ((1, "cyan"), (2, "red")):
            ax.contour(lateral, depth, (frame.mask == label).astype(float), levels=[0.5], colors=c, linewidths=1.0)
        area = (frame.mask == 1).sum() / vein0
        ax.set_title(f"{frame.force_n:.1f} N   (vein area {100 * area:.0f} % of 2 N)")
        ax = axes[1, col]
        ax.imshow(colour, extent=extent)
        step = 16
        sel = (slice(step // 2, n, step), slice(step // 2, n, step))
        u = frame.flow[sel]
        ax.quiver(lateral[sel], depth[sel], u[..., 0] * px, u[..., 1] * px, angles="xy", scale_units="xy",
                  scale=2.0, width=0.004, color="k")
        outside = ~frame.inside_reference
        if outside.any():
            ax.contourf(lateral, depth, outside.astype(float), levels=[0.5, 1.5], hatches=["///"], colors="none")
        mean = np.linalg.norm(frame.flow, axis=-1).mean()
        ax.set_title(f"GT flow from 2 N, mean |u| = {mean:.1f} px")
        for a in axes[:, col]:
            a.set_xlabel("lateral (mm)")
            a.set_ylabel("depth (mm)")
            a.set_xlim(extent[0], extent[1])
            a.set_ylim(extent[2], extent[3])
    fig.suptitle(f"usflow.sim palpation, location seed {args.seed}: femoral vein (cyan) collapses, artery (red) keeps its shape")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
