"""Figures of force-conditioned synthesis: a metric against force per method (thesis Figs 5.4–5.6)."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usflow.eval.synthesis import SYNTHESIS_COLUMNS  # noqa: E402

__all__ = ["metric_against_force"]


def metric_against_force(values: Mapping[str, Mapping[float, Mapping[str, list[float]]]], metric: str, *,
                         pair_forces: tuple[float, float] | None = None, title: str = ""):
    """``values[method][force][metric]`` per-location lists → a Figure: the mean over locations against force, one
    line per method, the spread over locations (25–75 %) shaded; the pair's forces dotted. Returns the Figure."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, by_force in values.items():
        forces = sorted(f for f in by_force if metric in by_force[f])
        if not forces:
            continue
        per_force = [np.asarray(by_force[f][metric], dtype=float) for f in forces]
        per_force = [v[np.isfinite(v)] for v in per_force]
        keep = [i for i, v in enumerate(per_force) if v.size]
        x = np.asarray(forces)[keep]
        means = np.array([per_force[i].mean() for i in keep])
        low = np.array([np.percentile(per_force[i], 25) for i in keep])
        high = np.array([np.percentile(per_force[i], 75) for i in keep])
        line, = ax.plot(x, means, "o-", lw=1.5, ms=3, label=method)
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.15, lw=0)
    for force in pair_forces or ():
        ax.axvline(force, color="k", ls=":", lw=1)
    ax.set(xlabel="probe force (N)", ylabel=SYNTHESIS_COLUMNS[metric][0], title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
