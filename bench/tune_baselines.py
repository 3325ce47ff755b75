"""Classical baselines tuned on validation: every setting of a grid scored by end-point error on the val
split, the best setting of each method then measured on the test pair sets beside its default.

    .venv/bin/python bench/tune_baselines.py [--methods [dis farneback demons]] [--checkpoint A.ckpt ...]
        [--chain-alpha A ...] [--final-refinement STEPS ...] [--out DIR]
        [hydra overrides of eval.py's config, e.g. data.root=DIR]

Validation pairs: the val split's 2 N → 6, 10 and 14 N pairs, the pairs every U-RAFT choice in
docs/registration.md was made on; ``--checkpoint`` scores trained registrars on the same pairs (and on the
test sets), ``--chain-alpha`` a guided chain with its DIS step at other smoothness weights,
``--final-refinement`` each checkpoint with these final variational refinements (YAML lists of steps, as
``model.net.final_refinement``). Writes, under
``--out`` (default outputs/tune_baselines, never overwritten): validation.md (every setting, best first),
test.md / test.csv (eval.py's columns) and validation_pareto.png (EPE against SSIM, with the true flow's
SSIM: SSIM above it means the flow fits speckle rather than tissue).
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from torch.utils.data import DataLoader  # noqa: E402
from tqdm.auto import tqdm  # noqa: E402

from usflow.baselines.base import Registrar  # noqa: E402
from usflow.data.datasets import ForcePairDataset, PairSpec  # noqa: E402
from usflow.eval.metrics import registration_metrics  # noqa: E402
from usflow.eval.tables import summarise, write_tables  # noqa: E402
from usflow.models.raft import RAFTRegistrar, final_refiners  # noqa: E402
from usflow.registration import CLASSICAL, load_registrar  # noqa: E402

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FEATURE_RADIUS = 8  # px, as eval.py's F-SSIM
# each method's grid: argument → values (the other arguments keep their defaults)
GRIDS = {
    "dis": {"finest_scale": [0, 1, 2], "variational_alpha": [10.0, 20.0, 40.0, 80.0], "variational_iterations": [5, 20]},
    "farneback": {"winsize": [11, 21, 31, 41], "levels": [3, 4, 5], "poly_n": [5, 7]},
    "demons": {"variant": ["symmetric", "diffeomorphic"], "iterations": [50, 200], "smoothing_sigma": [1.0, 2.0, 3.0]},
}
SCORED = ("epe", "ssim", "folding_pct")


def pair_batch(dataset: ForcePairDataset, what: str) -> dict[str, torch.Tensor]:
    """All pairs of a dataset as one batch (``reference`` ``(N, 1, H, W)``, ``flow`` ``(N, 2, H, W)``, ...)."""
    if len(dataset) == 0:
        raise ValueError(f"{what}: no pairs in the dataset (sequences need frames at these forces)")
    return next(iter(DataLoader(dataset, batch_size=len(dataset))))


def measure(net: Registrar, batches: list[dict]) -> dict[str, list[float]]:
    """Per-pair metrics of ``net`` over ``batches`` (eval.py's metrics), plus ``ms_per_pair``."""
    values: dict[str, list[float]] = {}
    for batch in batches:
        start = time.perf_counter()
        with torch.no_grad():
            flow = net(batch["deformed"], batch["reference"])
        ms = 1e3 * (time.perf_counter() - start) / len(flow)
        metrics = {k: v.tolist() for k, v in registration_metrics(batch, flow).items()}
        metrics["ms_per_pair"] = [ms] * len(flow)
        for key, v in metrics.items():
            values.setdefault(key, []).extend(v)
    return values


def mean(values: dict[str, list[float]], key: str) -> float:
    return float(np.nanmean(values[key]))


def label(method: str, setting: dict) -> str:
    return f"{method} ({', '.join(f'{k}={v}' for k, v in setting.items())})" if setting else f"{method} (default)"


def grid_settings(grid: dict[str, list]) -> list[dict]:
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def summary(values: dict[str, list[float]]) -> dict[str, float]:
    return {key: mean(values, key) for key in SCORED}


def tune(method: str, val: list[dict]) -> tuple[list[tuple[str, dict]], dict]:
    """Every setting of ``method``'s grid and its default scored on ``val``: ``[(label, values)]`` and the
    setting with the lowest mean EPE."""
    scores, settings = [], grid_settings(GRIDS[method])
    for setting in tqdm(settings, desc=f"tuning {method}", unit="setting"):
        scores.append((label(method, setting), measure(CLASSICAL[method](**setting), val)))
    epes = [mean(v, "epe") for _, v in scores]
    best = settings[int(np.argmin(epes))]
    print(f"{method}: best on validation {label(method, best)}, EPE {min(epes):.3f} px")
    scores.append((label(method, {}), measure(CLASSICAL[method](), val)))
    return scores, best


def checkpoint_name(path: str) -> str:
    """A checkpoint's name in the tables: ``<run folder>/<file>`` for a training checkpoint, else the file's stem."""
    return f"{Path(path).resolve().parents[1].name}/{Path(path).name}" if Path(path).suffix == ".ckpt" else Path(path).stem


def checkpoint_variants(
    path: str, name: str, chain_alphas: list[float], final_refinements: dict[str, list[dict]]
) -> dict[str, Registrar]:
    """The checkpoint's registrar as trained; if it runs DIS, at each of ``chain_alphas``; if it is a U-RAFT,
    with each of ``final_refinements`` (spec → refinement steps) in place of its own."""
    net = load_registrar(path)
    variants = {name: net}
    if chain_alphas and net.config.get("init_method") != "dis":
        print(f"--chain-alpha: {name} runs no DIS step, scored as it is")
    elif chain_alphas:
        variants.update({f"{name}, DIS alpha={a:g}": with_dis_alpha(load_registrar(path), a) for a in chain_alphas})
    if final_refinements and not isinstance(net, RAFTRegistrar):
        print(f"--final-refinement: {name} is not a U-RAFT, scored as it is")
    elif final_refinements:
        variants.update({f"{name}, final {spec}": with_final_refinement(load_registrar(path), steps)
                         for spec, steps in final_refinements.items()})
    return variants


def with_dis_alpha(net: Registrar, alpha: float) -> Registrar:
    """``net`` (a U-RAFT guiding DIS), changed in place: its DIS step's variational weight set to ``alpha``.
    It is the chain's SSIM / EPE trade-off; the refinement stays the one trained."""
    options = {**net.config["init_options"], "variational_alpha": alpha}
    net.initialiser = CLASSICAL["dis"](**options)
    return net


def refinement_steps(spec: str) -> list[dict]:
    """A YAML list of refinement steps (``"[]"``: none; ``"[{alpha: 20, gamma: 0}, {alpha: 12}]"``) → the list,
    checked as ``model.net.final_refinement`` is."""
    steps = yaml.safe_load(spec)
    try:
        final_refiners(steps)
    except (ValueError, TypeError) as error:
        raise ValueError(f"--final-refinement {spec!r}: expected a YAML list of steps, e.g. '[{{alpha: 12}}]' ({error})")
    return steps


def with_final_refinement(net: RAFTRegistrar, steps: list[dict]) -> RAFTRegistrar:
    """``net``, changed in place: its final refinement replaced by ``steps``; the network stays the one trained."""
    net.set_final_refinement(steps)
    return net


def validation_table(scores: list[tuple[str, dict]]) -> str:
    """Markdown of validation scores, best EPE first."""
    lines = ["| setting | EPE px | SSIM | folding % | ms/pair |", "|---|---|---|---|---|"]
    for name, v in sorted(scores, key=lambda s: mean(s[1], "epe")):
        cells = [f"{mean(v, 'epe'):.3f}", f"{mean(v, 'ssim'):.3f}", f"{mean(v, 'folding_pct'):.2f}", f"{mean(v, 'ms_per_pair'):.1f}"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def pareto_figure(points: dict[str, list[dict]], truth_ssim: float, path: Path) -> None:
    """EPE against SSIM on validation, one marker per setting; ``points[group]`` = list of mean scores."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for group, scores in points.items():
        ax.scatter([s["ssim"] for s in scores], [s["epe"] for s in scores], label=group, s=22 if len(scores) > 1 else 60)
    ax.axvline(truth_ssim, color="k", linestyle="--", linewidth=1, label=f"true flow's SSIM ({truth_ssim:.3f})")
    ax.set_xlabel("SSIM(I'_d, I_d)")
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 1.5, 2.0, 3.0, 5.0)))
    ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_ylabel("EPE px, log scale (lower is better)")
    ax.set_title("validation pairs")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="*", default=list(GRIDS), choices=list(GRIDS),
                        help="classical methods to tune (none: score the checkpoints only)")
    parser.add_argument("--checkpoint", nargs="*", default=[], help="trained registrars to score on the same pairs")
    parser.add_argument("--chain-alpha", nargs="*", type=float, default=[], metavar="ALPHA",
                        help="also score each checkpoint (a U-RAFT guiding DIS) with its DIS step at these weights")
    parser.add_argument("--final-refinement", nargs="*", default=[], metavar="STEPS",
                        help="also score each checkpoint (a U-RAFT) with these final refinements, YAML lists of steps")
    parser.add_argument("--out", default="outputs/tune_baselines", help="output folder (must not exist)")
    parser.add_argument("--val-forces", nargs="+", type=float, default=[6.0, 10.0, 14.0], metavar="N",
                        help="validation pairs: 2 N against each of these forces")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("overrides", nargs="*", help="hydra overrides of eval.py's config (data.root=DIR, ...)")
    args = parser.parse_args()
    out = Path(args.out)
    if out.exists():
        parser.error(f"--out {out}: exists; move it away or name a new folder")
    names = [checkpoint_name(c) for c in args.checkpoint]
    if len(set(names)) < len(names):
        parser.error(f"--checkpoint: two files share a table name ({', '.join(names)}); export or rename one")
    if not args.methods and not args.checkpoint:
        parser.error("nothing to score: name --methods, --checkpoint or both")
    missing = [c for c in args.checkpoint if not Path(c).is_file()]
    if missing:
        parser.error(f"--checkpoint {missing[0]}: no such file (expected a U-RAFT checkpoint)")
    try:
        final_refinements = {spec: refinement_steps(spec) for spec in args.final_refinement}
    except ValueError as error:
        parser.error(str(error))
    torch.set_num_threads(args.threads)

    with initialize_config_dir(str(CONFIGS), version_base=None):
        cfg = compose("eval", overrides=args.overrides)
    data = instantiate(cfg.data)
    data.setup()
    val_split, test_split = data.dataset.split("val"), data.dataset.split("test")
    val = [
        pair_batch(ForcePairDataset(val_split, PairSpec(2.0, f, 1.0), feature_radius=FEATURE_RADIUS), f"val 2 N -> {f:g} N")
        for f in args.val_forces
    ]
    tests = {
        name: [pair_batch(ForcePairDataset(test_split, spec, feature_radius=FEATURE_RADIUS), f"test {name}")]
        for name, spec in data.test_specs.items()
    }

    truth_ssim = float(torch.cat([registration_metrics(b, b["flow"])["ssim"] for b in val]).mean())
    chosen: dict[str, Registrar] = {}  # name → registrar measured on the test sets
    points: dict[str, list[dict]] = {}  # figure group → mean validation scores
    tables = []
    for method in args.methods:
        scores, best = tune(method, val)
        chosen[label(method, {})], chosen[f"{method} tuned"] = CLASSICAL[method](), CLASSICAL[method](**best)
        points[method] = [summary(v) for _, v in scores]
        tables.append(f"### {method}\n\nTuned: {label(method, best)}.\n\n" + validation_table(scores))
    for path in args.checkpoint:
        name = checkpoint_name(path)
        variants = checkpoint_variants(path, name, args.chain_alpha, final_refinements)
        scores = [(variant, measure(net, val)) for variant, net in variants.items()]
        chosen.update(variants)
        points[name] = [summary(v) for _, v in scores]
        tables.append(f"### {name}\n\n" + validation_table(scores))

    out.mkdir(parents=True)
    (out / "validation.md").write_text(
        f"Validation: {sum(len(b['flow']) for b in val)} pairs, 2 N → {', '.join(f'{f:g}' for f in args.val_forces)} N; "
        f"the true flow's SSIM is {truth_ssim:.3f}.\n\n" + "\n".join(tables)
    )
    pareto_figure(points, truth_ssim, out / "validation_pareto.png")
    rows = []
    for name, net in tqdm(chosen.items(), desc="test sets", unit="method"):
        rows += summarise(name, {pair_set: measure(net, batches) for pair_set, batches in tests.items()})
    md, _ = write_tables(rows, out, "test")
    print(md.read_text())
    print(f"outputs written to: {out}")


if __name__ == "__main__":
    main()
