"""Multirun summary of scan experiments: one table and one Fig 3.4 per surface × trajectory.

``python scan.py -m controller=...`` runs one job per controller; :class:`ScanSummary` (a Hydra
callback, configured in configs/scan.yaml) then calls :func:`write_summary` on the sweep directory.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from usflow.robot import plots
from usflow.robot.experiment import results_table
from usflow.result_files import write_text_atomic

__all__ = ["ScanSummary", "write_summary"]


def write_summary(sweep_dir: str | Path) -> str:
    """Gather ``*/metrics.json`` under ``sweep_dir``; write ``summary.md`` (per surface × trajectory:
    every controller and the two bounds; then ZNCC by run × surface × trajectory) and
    ``force_boxplots_<surface>_<trajectory>.png``. Returns the markdown."""
    sweep_dir = Path(sweep_dir)
    paths = sorted(sweep_dir.glob("*/metrics.json"), key=lambda p: (not p.parent.name.isdigit(), int(p.parent.name)
                   if p.parent.name.isdigit() else 0, p.parent.name))  # Hydra job numbers in numeric order
    jobs = [(p.parent, json.loads(p.read_text())) for p in paths]
    if not jobs:
        raise ValueError(f"sweep_dir {sweep_dir} holds no */metrics.json")
    groups: dict[tuple[str, str], list] = {}
    for job_dir, m in jobs:
        groups.setdefault((m["surface"], m["trajectory"]), []).append((job_dir, m))
    text, zncc = ["# Scan experiment summary\n"], {}
    for (surface, trajectory), members in groups.items():
        runs, names, forces = {}, {}, {}
        bounds = [(job_dir, m, k) for job_dir, m in members[:1] for k in m["runs"] if k != "controller"]
        for job_dir, m, key in [(d, m, "controller") for d, m in members] + bounds:
            label = m["names"][key]
            runs[label], names[label] = m["runs"][key], label
            traces = np.load(job_dir / f"traces_{key}.npz")
            forces[label] = traces["wrench"][traces["t_s"] >= m["sweep_start_s"], :3]
            zncc.setdefault(label, {})[(surface, trajectory)] = m["runs"][key]["zncc_mean"]
        text.append(f"## {surface}, {trajectory} trajectory\n\n{results_table(runs, names)}")
        plots.force_boxplots(forces, sweep_dir / f"force_boxplots_{surface}_{trajectory}.png",
                             desired=members[0][1]["desired_force_n"])
    columns = list(groups)
    header = " | ".join(f"{s} ({t})" for s, t in columns)
    text.append(f"## Mean ZNCC\n\n| run | {header} |\n|---|" + "---|" * len(columns))
    for label, by_group in zncc.items():
        text.append(f"| {label} | " + " | ".join(f"{by_group[c]:.3f}" if c in by_group else "-" for c in columns) + " |")
    markdown = "\n".join(text) + "\n"
    write_text_atomic(sweep_dir / "summary.md", markdown)
    return markdown


class ScanSummary(Callback):
    """Hydra callback: :func:`write_summary` at the end of a multirun."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        write_summary(config.hydra.sweep.dir)
