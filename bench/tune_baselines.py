"""Classical baselines tuned on validation: every setting of a grid scored on the val split by end-point
error (ground truth) and by the unsupervised selection criterion (usflow.eval.criteria, what real data
allows); each family's setting chosen by either is then measured on the test pair sets beside its default.

    .venv/bin/python bench/tune_baselines.py [--methods [dis farneback demons classical_chain]]
        [--checkpoint A.ckpt ...] [--iters K ...] [--out DIR] [--validation-only]
        [hydra overrides of eval.py's config, e.g. data.root=DIR]

Families: Farneback, DIS, Demons and ``classical_chain`` (a Pipeline: DIS → DIS at full resolution →
variational refinement, configs/model/classical_chain.yaml). Validation pairs: the val split's 2 N → 6, 10
and 14 N pairs, the pairs every U-RAFT choice in docs/registration.md was made on; ``--checkpoint`` scores
trained registrars (networks or pipelines) on the same pairs (and on the test sets); ``--iters``: each network among
them (a RAFT registrar) also at these update-iteration counts, rows of their own. Writes, under ``--out`` (default
outputs/tune_baselines, never overwritten): validation.md (each family's two choices and the Spearman
correlation of criterion and −EPE over its settings, then every setting, best EPE first), test.md /
test.csv (eval.py's columns, with the per-location spread of EPE), chosen_settings.yaml (family →
``by_epe`` / ``by_criterion``, each a ``net:`` entry of a model config), validation_criterion.png (per
family, criterion against EPE, both choices marked) and validation_pareto.png (EPE against SSIM, with the
true flow's SSIM: SSIM above it means the flow fits speckle rather than tissue).
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import SimpleITK as sitk  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from scipy.stats import spearmanr  # noqa: E402
from torch.utils.data import DataLoader  # noqa: E402
from tqdm.auto import tqdm  # noqa: E402

from usflow.baselines import DISRegistrar, VariationalRefinementRegistrar  # noqa: E402
from usflow.baselines.base import Registrar  # noqa: E402
from usflow.data.datasets import ForcePairDataset, PairSpec  # noqa: E402
from usflow.eval.criteria import LAMBDA_FB, LAMBDA_FOLD, score_registrar  # noqa: E402
from usflow.eval.metrics import registration_metrics  # noqa: E402
from usflow.eval.statistics import nan_mean  # noqa: E402
from usflow.eval.tables import summarise, write_tables  # noqa: E402
from usflow.models.raft import iteration_variants  # noqa: E402
from usflow.pipeline import Pipeline  # noqa: E402
from usflow.registration import CLASSICAL, load_registrar, registrar_record  # noqa: E402

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FEATURE_RADIUS = 8  # px, as eval.py's F-SSIM


def classical_chain(*, dis_alpha: float | None = None, refinement_alpha: float = 20.0) -> Pipeline:
    """configs/model/classical_chain.yaml's pipeline: DIS ("medium") → DIS at full resolution (variational weight
    ``dis_alpha``, ``None``: the preset's) → variational refinement alone (weight ``refinement_alpha``)."""
    return Pipeline(stages=[
        DISRegistrar(preset="medium"),
        DISRegistrar(preset="medium", finest_scale=0, variational_alpha=dis_alpha),
        VariationalRefinementRegistrar(alpha=refinement_alpha),
    ])


# each tuned family: how to build one setting, and its grid (argument → values; the rest keep their defaults)
FAMILIES = {"farneback": CLASSICAL["farneback"], "dis": CLASSICAL["dis"], "demons": CLASSICAL["demons"],
            "classical_chain": classical_chain}
GRIDS = {
    "dis": {"finest_scale": [0, 1, 2], "variational_alpha": [10.0, 20.0, 40.0, 80.0], "variational_iterations": [5, 20]},
    "farneback": {"winsize": [11, 21, 31, 41], "levels": [3, 4, 5], "poly_n": [5, 7]},
    "demons": {"variant": ["symmetric", "diffeomorphic"], "iterations": [50, 200], "smoothing_sigma": [1.0, 2.0, 3.0]},
    "classical_chain": {"dis_alpha": [10.0, 20.0, 40.0], "refinement_alpha": [5.0, 10.0, 20.0]},
}
SCORED = ("epe", "ssim", "folding_pct", "selection_score")


@dataclass
class Tuning:
    """One family scored on validation: ``scores`` ``[(label, per-pair values)]`` (the grid, then the default),
    the grid settings chosen by lowest mean EPE and by highest mean criterion, and the Spearman correlation of
    criterion and −EPE over all scored settings."""

    family: str
    scores: list[tuple[str, dict]]
    by_epe: dict
    by_criterion: dict
    spearman: float


def pair_batch(dataset: ForcePairDataset, what: str) -> dict[str, torch.Tensor]:
    """All pairs of a dataset as one batch (``reference`` ``(N, 1, H, W)``, ``flow`` ``(N, 2, H, W)``, ...)."""
    if len(dataset) == 0:
        raise ValueError(f"{what}: no pairs in the dataset (sequences need frames at these forces)")
    return next(iter(DataLoader(dataset, batch_size=len(dataset))))


def measure(net: Registrar, batches: list[dict]) -> tuple[dict[str, list[float]], list[torch.Tensor]]:
    """Per-pair metrics of ``net`` over ``batches`` (eval.py's metrics), plus ``ms_per_pair`` and the pairs'
    ``sequence`` names (their locations); and the flows, one ``(B, 2, H, W)`` per batch."""
    values: dict[str, list[float]] = {}
    flows = []
    for batch in batches:
        start = time.perf_counter()
        with torch.no_grad():
            flow = net(batch["deformed"], batch["reference"])
        ms = 1e3 * (time.perf_counter() - start) / len(flow)
        metrics = {k: v.tolist() for k, v in registration_metrics(batch, flow).items()}
        metrics["ms_per_pair"] = [ms] * len(flow)
        metrics["sequence"] = list(batch["sequence"])
        for key, v in metrics.items():
            values.setdefault(key, []).extend(v)
        flows.append(flow)
    return values, flows


def mean(values: dict[str, list[float]], key: str) -> float:
    return nan_mean(values[key])


def label(method: str, setting: dict) -> str:
    return f"{method} ({', '.join(f'{k}={v}' for k, v in setting.items())})" if setting else f"{method} (default)"


def grids_with(changes: list[str]) -> dict[str, dict[str, list]]:
    """:data:`GRIDS` with ``FAMILY.ARG=V1,V2`` changes (values read as YAML scalars); a one-line error otherwise."""
    grids = {family: dict(grid) for family, grid in GRIDS.items()}
    for change in changes:
        key, _, values = change.partition("=")
        family, _, arg = key.partition(".")
        if family not in grids or not arg or not values:
            raise ValueError(f"--grid {change!r}: expected FAMILY.ARG=V1,V2 with FAMILY one of {', '.join(grids)}")
        grids[family][arg] = [yaml.safe_load(v) for v in values.split(",")]
    return grids


def grid_settings(grid: dict[str, list]) -> list[dict]:
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def summary(values: dict[str, list[float]]) -> dict[str, float]:
    return {key: mean(values, key) for key in SCORED}


def validate(net: Registrar, val: list[dict]) -> dict[str, list[float]]:
    """Per-pair validation values of ``net``: eval.py's metrics (:func:`measure`, ground truth) and the terms
    of the selection criterion (:func:`usflow.eval.criteria.score_registrar`, none), from one forward flow per pair."""
    metrics, flows = measure(net, val)
    return {**metrics, **score_registrar(net, val, forward_flows=flows)}


def tune(family: str, val: list[dict], grid: dict[str, list] | None = None) -> Tuning:
    """Every setting of ``family``'s grid (``grid``, default :data:`GRIDS`) and its default scored on ``val``;
    the grid's choices by EPE and by the criterion."""
    settings, build = grid_settings(grid or GRIDS[family]), FAMILIES[family]
    scores = [(label(family, s), validate(build(**s), val))
              for s in tqdm(settings, desc=f"tuning {family}", unit="setting")]
    epes, criteria = [mean(v, "epe") for _, v in scores], [mean(v, "selection_score") for _, v in scores]
    by_epe, by_criterion = settings[int(np.argmin(epes))], settings[int(np.argmax(criteria))]
    scores.append((label(family, {}), validate(build(), val)))
    rho = spearmanr([mean(v, "selection_score") for _, v in scores], [-mean(v, "epe") for _, v in scores]).statistic
    print(f"{family}: by EPE {label(family, by_epe)} ({min(epes):.3f} px), by criterion {label(family, by_criterion)} "
          f"({mean(dict(scores)[label(family, by_criterion)], 'epe'):.3f} px); Spearman rho {rho:.2f}")
    return Tuning(family, scores, by_epe, by_criterion, float(rho))


def net_config(net: Registrar) -> dict:
    """``net`` as the ``net:`` entry of a model config (``_target_`` and its arguments; a pipeline's stages alike)."""
    if isinstance(net, Pipeline):
        return {"_target_": "usflow.pipeline.Pipeline", "stages": [net_config(stage) for stage in net.stages]}
    record = registrar_record(net)
    return {"_target_": record["target"], **record["kwargs"]}


def chosen_settings_yaml(tunings: list[Tuning]) -> str:
    """chosen_settings.yaml: family → ``by_epe`` / ``by_criterion`` model-config ``net:`` entries."""
    chosen = {t.family: {"by_epe": net_config(FAMILIES[t.family](**t.by_epe)),
                         "by_criterion": net_config(FAMILIES[t.family](**t.by_criterion))} for t in tunings}
    return ("# bench/tune_baselines.py: each family's setting chosen on validation by ground-truth EPE (by_epe)\n"
            "# and by the unsupervised criterion of usflow.eval.criteria (by_criterion);\n"
            "# each is a `net:` entry of configs/model/<family>.yaml\n"
            + yaml.safe_dump(chosen, sort_keys=False))


def checkpoint_name(path: str) -> str:
    """A checkpoint's name in the tables: ``<run folder>/<file>`` for a training checkpoint, else the file's stem."""
    return f"{Path(path).resolve().parents[1].name}/{Path(path).name}" if Path(path).suffix == ".ckpt" else Path(path).stem


# validation.md's columns: header, key of the per-pair values, format of their mean
VALIDATION_COLUMNS = (
    ("EPE px", "epe", "{:.3f}"), ("criterion", "selection_score", "{:+.4f}"), ("SSIM gain", "photometric_gain", "{:+.4f}"),
    ("FB error px", "fb_error_px", "{:.3f}"), ("SSIM", "ssim", "{:.3f}"), ("folding %", "folding_pct", "{:.2f}"),
    ("ms/pair", "ms_per_pair", "{:.1f}"),
)


def validation_table(scores: list[tuple[str, dict]]) -> str:
    """Markdown of validation scores, best EPE first."""
    header = ["setting", *(h for h, _, _ in VALIDATION_COLUMNS)]
    lines = [_markdown_row(header), "|---" * len(header) + "|"]
    for name, v in sorted(scores, key=lambda s: mean(s[1], "epe")):
        lines.append(_markdown_row([name, *(fmt.format(mean(v, key)) for _, key, fmt in VALIDATION_COLUMNS)]))
    return "\n".join(lines) + "\n"


def tuning_section(t: Tuning) -> str:
    """validation.md's section of one family: its two choices, the rank correlation, every setting."""
    return (f"### {t.family}\n\nBy EPE: {label(t.family, t.by_epe)}.\nBy criterion: {label(t.family, t.by_criterion)}.\n"
            f"Spearman rho(criterion, -EPE) over {len(t.scores)} settings: {t.spearman:.3f}.\n\n"
            + validation_table(t.scores))


def choices_table(tunings: list[Tuning]) -> str:
    """Markdown: per family, the setting each selection rule chose, its validation EPE, and the rank correlation."""
    header = ["family", "by EPE", "EPE px", "by criterion", "EPE px", "Spearman rho(criterion, -EPE)"]
    lines = [_markdown_row(header), "|---" * len(header) + "|"]
    for t in tunings:
        scores = dict(t.scores)
        a, b = label(t.family, t.by_epe), label(t.family, t.by_criterion)
        cells = [a, f"{mean(scores[a], 'epe'):.3f}", b, f"{mean(scores[b], 'epe'):.3f}", f"{t.spearman:.3f}"]
        lines.append(_markdown_row([t.family, *cells]))
    return "\n".join(lines) + "\n"


def _markdown_row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def criterion_figure(tunings: list[Tuning], path: Path) -> None:
    """Per family, the criterion against EPE on validation for every setting, both choices marked."""
    fig, axes = plt.subplots(1, len(tunings), figsize=(4.0 * len(tunings), 3.8), squeeze=False)
    for ax, t in zip(axes[0], tunings):
        scores = dict(t.scores)
        ax.scatter([mean(v, "epe") for v in scores.values()], [mean(v, "selection_score") for v in scores.values()],
                   s=22, color="0.45", label="settings")
        for setting, marker, text in ((t.by_epe, "o", "chosen by EPE"), (t.by_criterion, "*", "chosen by criterion")):
            v = scores[label(t.family, setting)]
            ax.scatter([mean(v, "epe")], [mean(v, "selection_score")], s=160, marker=marker, facecolors="none",
                       edgecolors="C3" if marker == "o" else "C0", linewidths=1.6, label=text)
        ax.set_title(f"{t.family} (Spearman rho {t.spearman:.2f})", fontsize=10)
        ax.set_xlabel("EPE px (ground truth)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("selection score (no ground truth)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("validation pairs: every setting of each family")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
    parser.add_argument("--methods", nargs="*", default=list(FAMILIES), choices=list(FAMILIES),
                        help="classical families to tune (none: score the checkpoints only)")
    parser.add_argument("--checkpoint", nargs="*", default=[], help="trained registrars to score on the same pairs")
    parser.add_argument("--out", default="outputs/tune_baselines", help="output folder (must not exist)")
    parser.add_argument("--val-forces", nargs="+", type=float, default=[6.0, 10.0, 14.0], metavar="N",
                        help="validation pairs: 2 N against each of these forces")
    parser.add_argument("--grid", nargs="*", default=[], metavar="FAMILY.ARG=V1,V2",
                        help="replace one argument's values in a family's grid, e.g. demons.iterations=200,500")
    parser.add_argument("--iters", nargs="*", type=int, default=[], metavar="K", help="checkpoints' networks also at K iterations")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--validation-only", action="store_true", help="stop after the validation outputs (no test sets)")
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
        grids = grids_with(args.grid)
    except ValueError as error:
        parser.error(str(error))
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)  # the classical methods' own thread pools, so ms/pair is at --threads
    sitk.ProcessObject.SetGlobalDefaultNumberOfThreads(args.threads)

    with initialize_config_dir(str(CONFIGS), version_base=None):
        cfg = compose("eval", overrides=args.overrides)
    data = instantiate(cfg.data)
    data.setup()
    val_split = data.split_sequences("val")
    val = [
        pair_batch(ForcePairDataset(val_split, PairSpec(2.0, f, 1.0), feature_radius=FEATURE_RADIUS), f"val 2 N -> {f:g} N")
        for f in args.val_forces
    ]
    truth_ssim = float(torch.cat([registration_metrics(b, b["flow"])["ssim"] for b in val]).mean())
    chosen: dict[str, tuple[str, Registrar]] = {}  # table name → (setting, registrar) measured on the test sets
    points: dict[str, list[dict]] = {}  # figure group → mean validation scores
    tunings = [tune(family, val, grids[family]) for family in args.methods]
    for t in tunings:
        build = FAMILIES[t.family]
        chosen[label(t.family, {})] = (label(t.family, {}), build())
        chosen[f"{t.family} by EPE"] = (label(t.family, t.by_epe), build(**t.by_epe))
        chosen[f"{t.family} by criterion"] = (label(t.family, t.by_criterion), build(**t.by_criterion))
        points[t.family] = [summary(v) for _, v in t.scores]
    tables = [tuning_section(t) for t in tunings]
    for path in args.checkpoint:
        name = checkpoint_name(path)
        variants = iteration_variants(name, load_registrar(path), args.iters)
        scores = [(variant, validate(v, val)) for variant, v in variants.items()]
        chosen.update({variant: (variant, v) for variant, v in variants.items()})
        points[name] = [summary(v) for _, v in scores]
        tables.append(f"### {name}\n\n" + validation_table(scores))

    out.mkdir(parents=True)
    (out / "validation.md").write_text(
        f"Validation: {sum(len(b['flow']) for b in val)} pairs, 2 N → {', '.join(f'{f:g}' for f in args.val_forces)} N; "
        f"the true flow's SSIM is {truth_ssim:.3f}. Criterion (usflow.eval.criteria): SSIM gain − {LAMBDA_FB:g} · FB "
        f"error px − {LAMBDA_FOLD:g} · folding %.\n\n" + (choices_table(tunings) + "\n" if tunings else "") + "\n".join(tables)
    )
    if tunings:
        (out / "chosen_settings.yaml").write_text(chosen_settings_yaml(tunings))
        criterion_figure(tunings, out / "validation_criterion.png")
    pareto_figure(points, truth_ssim, out / "validation_pareto.png")
    if args.validation_only:
        print(f"validation outputs written to: {out}")
        return
    test_split = data.split_sequences("test")
    tests = {
        name: [pair_batch(ForcePairDataset(test_split, spec, feature_radius=FEATURE_RADIUS), f"test {name}")]
        for name, spec in data.test_specs.items()
    }
    measured: dict[str, dict] = {}  # setting → per-pair test values (a setting chosen by both rules runs once)
    rows = []
    for name, (setting, net) in tqdm(chosen.items(), desc="test sets", unit="method"):
        if setting not in measured:
            measured[setting] = {pair_set: measure(net, batches)[0] for pair_set, batches in tests.items()}
        rows += summarise(name, measured[setting], pixel_spacing_mm=data.test_dataset.info.pixel_spacing_mm)
    md, _ = write_tables(rows, out, "test")
    print(md.read_text())
    print(f"outputs written to: {out}")


if __name__ == "__main__":
    main()
