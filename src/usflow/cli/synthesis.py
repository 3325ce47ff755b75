"""``python eval.py task=synthesis``: K_const and K_var (and the rows that keep them honest) on unseen locations —
SSIM, PSNR and vessel IoU against the real image and mask at each evaluation force (thesis Section 5.3.1)."""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tqdm.auto import tqdm

from usflow.cli.common import log
from usflow.data.synthesis import location_pair
from usflow.result_files import save_figure
from usflow.eval.synthesis import force_columns, synthesis_metrics, write_force_tables
from usflow.eval.synthesis_figures import metric_against_force
from usflow.eval.video_figures import image_strip
from usflow.synthesis import ConstantStiffness, ForcePair, NearestRealFrame, VariableStiffness
from usflow.synthesis.variable_stiffness import load_variable_stiffness

__all__ = ["registrar_pair", "ground_truth_pair", "synthesis_generators", "evaluate_synthesis"]

def registrar_pair(item: dict) -> ForcePair:
    """A location's pair with the registrar's flow (what a scanner's data gives)."""
    return location_pair(item)


def ground_truth_pair(item: dict) -> ForcePair | None:
    """A location's pair with the true 2 N → 10 N flow (undefined pixels as zero); None where the data has none."""
    if "gt_flow" not in item:
        return None
    return dataclasses.replace(location_pair(item), flow=torch.nan_to_num(item["gt_flow"]))


def synthesis_generators(cfg: DictConfig) -> dict:
    """Table name → (generator, how its starting pair is made from a location item): K_const from the registrar's
    flow and from the ground-truth flow, the nearest real frame, and with ``cfg.synthesis.checkpoint`` K_var (image
    branch) and its flow branch, one network for both."""
    rows = {"kconst": (ConstantStiffness(), registrar_pair),
            "kconst_ground_truth_flow": (ConstantStiffness(), ground_truth_pair),
            "nearest_real_frame": (NearestRealFrame(), registrar_pair)}
    checkpoint = cfg.synthesis.get("checkpoint")
    if checkpoint:
        kvar = load_variable_stiffness(checkpoint)
        flow_branch = VariableStiffness(kvar.model, max_step_n=kvar.max_step_n, branch="flow")
        rows.update({kvar.name: (kvar, registrar_pair), flow_branch.name: (flow_branch, registrar_pair)})
    return rows


def evaluate_synthesis(cfg: DictConfig) -> dict:
    """Every generator on every location of ``cfg.synthesis.split``; writes ``synthesis.md/.csv``, one figure per
    metric against force and an example grid (real and generated images at ``cfg.synthesis.example_forces`` of the
    first location). Returns ``values[method][force][metric]`` (per-location lists)."""
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = cfg.synthesis
    generators = synthesis_generators(cfg)
    datamodule = instantiate(settings.data)
    locations = datamodule.split_dataset(settings.split)
    targets = [float(f) for f in settings.forces]
    values: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    example = None
    for index in tqdm(range(len(locations)), desc="synthesis: locations"):
        item = locations[index]
        columns = force_columns(item["forces"].numpy(), targets, float(settings.tolerance_n))
        rows = torch.tensor(list(columns.values()), dtype=torch.long)
        truth, masks = item["images"][rows], None if "masks" not in item else item["masks"][rows]
        generated = {}
        for name, (generator, make_pair) in generators.items():
            start = make_pair(item)
            if start is None:
                continue
            generated[name] = generator.generate(start, item["forces"][rows])
            metrics = synthesis_metrics(generated[name], truth, masks)
            for k, target in enumerate(columns):
                for metric, v in metrics.items():
                    values[name][target][metric].append(float(v[k]))
        if example is None:
            example = (item, columns, generated)
    values = {m: {f: dict(by_metric) for f, by_metric in by_force.items()} for m, by_force in values.items()}
    pair_forces = tuple(float(settings.data.pair[k]) for k in ("reference_force_n", "deformed_force_n"))
    md, _ = write_force_tables(values, out_dir, "synthesis", highlight=tuple(settings.highlight_n))
    for metric in ("ssim", "psnr", "vessel_iou"):
        if any(metric in by_metric for by_force in values.values() for by_metric in by_force.values()):
            save_figure(metric_against_force(values, metric, pair_forces=pair_forces,
                                             title=f"{len(locations)} locations ({settings.split})"),
                        out_dir / f"synthesis_{metric}.png")
    _example_grid(example, [float(f) for f in settings.example_forces], out_dir / "synthesis_examples.png")
    log.info("synthesis table: %s", md)
    print(md.read_text())
    return values


def _example_grid(example, forces: list[float], out_path: Path) -> None:
    """Real and generated images of one location at the example forces (those it has a frame near)."""
    item, columns, generated = example
    picks = [k for k, target in enumerate(columns) if any(abs(target - f) < 1e-6 for f in forces)]
    if not picks:
        return
    labels = [f"{float(item['forces'][list(columns.values())[k]]):.1f} N" for k in picks]
    rows = {"real": item["images"][list(columns.values())][picks, 0].numpy()}
    rows.update({name: s.images[picks, 0].numpy() for name, s in generated.items()})
    image_strip(rows, labels, out_path, n_columns=len(picks))
