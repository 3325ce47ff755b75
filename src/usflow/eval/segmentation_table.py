"""Thesis Table 5.1 from the runs of ``python train.py -m experiment=seg_table51``: vessel IoU of a U-Net per
training set (real 2 N / 10 N images alone, together, or with synthetic or elastically deformed ones), over all
test images and per probe-force bin, as mean ± std over training seeds.

Each run folder holds the ``config.yaml`` that ``train.py`` saved (its ``data.train_set`` and ``seed`` say which
cell of the table it is) and the ``results.csv`` its test wrote (:func:`usflow.eval.tables.write_tables`, method
``unet``). Here a run's rows are renamed ``<train_set>_seed<seed>``, so :func:`usflow.eval.statistics.merge_seeds`
merges the seeds of a training set into one row per pair set (``all`` and each force bin of
:data:`usflow.eval.segmentation.FORCE_BINS`); the tables then pivot those rows, one row per training set.
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import torch
from omegaconf import OmegaConf

from usflow.data.segmentation_sets import TRAINING_SETS
from usflow.eval.segmentation import FORCE_BINS, SEGMENTATION_COLUMNS, force_bin
from usflow.eval.statistics import merge_seeds, split_seed
from usflow.eval.tables import format_cell
from usflow.result_files import write_csv_atomic, write_text_atomic

__all__ = ["BIN_NAMES", "find_runs", "read_runs", "validation_score", "collect_runs", "table51", "write_table51"]

log = logging.getLogger(__name__)

BIN_NAMES = tuple(force_bin(low) for low, _ in FORCE_BINS)  # the force bins' pair-set names ("2–6 N", …), in order
PAIR_SETS = ("all", *BIN_NAMES)  # the pair sets of a segmentation test, in table order
TEXT_COLUMNS = ("method", "pair_set")  # results.csv columns that are not numbers
LAST_CHECKPOINT = Path("checkpoints") / "last.ckpt"  # a run's final state, with its checkpoint record


def find_runs(folders: str | Path | Sequence[str | Path]) -> dict[tuple[str, int], Path]:
    """``(train_set, seed)`` → run folder, for every ``config.yaml`` under ``folders`` (one path or several,
    searched recursively; a folder may be a run itself) with a ``data.train_set`` and a ``results.csv`` beside it.

    Hydra's own copies (``.hydra/config.yaml``) are not runs. A run without ``results.csv`` (unfinished) or a
    config without ``data.train_set`` (not a Table 5.1 run) is skipped with a warning; two runs of one training set
    and seed, or no run at all, are an error."""
    folders = [Path(folders)] if isinstance(folders, (str, Path)) else [Path(f) for f in folders]
    for folder in folders:
        if not folder.is_dir():
            raise ValueError(f"folders: expected run folders of train.py -m experiment=seg_table51, "
                             f"{folder} is not a folder")
    runs: dict[tuple[str, int], Path] = {}
    for folder in folders:
        for config in sorted(folder.rglob("config.yaml")):
            if any(part.startswith(".") for part in config.relative_to(folder).parts):
                continue
            run, key = config.parent, _run_key(config)
            if key is None:
                log.warning("%s: no data.train_set in config.yaml (not a Table 5.1 run), skipped", run)
            elif not (run / "results.csv").is_file():
                log.warning("%s: no results.csv (an unfinished run), skipped", run)
            elif key in runs:
                raise ValueError(f"folders: two runs of train_set={key[0]} seed={key[1]}: {runs[key]} and {run}")
            else:
                runs[key] = run
    if not runs:
        raise ValueError(f"folders: no finished run (config.yaml with data.train_set, and results.csv) under "
                         f"{', '.join(map(str, folders))}")
    return runs


def _run_key(config: Path) -> tuple[str, int] | None:
    """A run's ``(data.train_set, seed)`` from its saved ``config.yaml``; None without a ``data.train_set``."""
    cfg = OmegaConf.load(config)
    train_set = OmegaConf.select(cfg, "data.train_set")
    if train_set is None:
        return None
    if cfg.get("seed") is None:
        raise ValueError(f"folders: {config} has data.train_set={train_set} but no seed; expected a train.py run config")
    return str(train_set), int(cfg.seed)


def read_runs(runs: Mapping[tuple[str, int], Path]) -> list[dict]:
    """The ``results.csv`` rows of :func:`find_runs`'s runs, each named ``<train_set>_seed<seed>``: ``pair_set``,
    ``n_pairs`` (int), every metric present (float; an empty cell is left out) and the run's ``val_vessel_iou``
    (:func:`validation_score`) when its checkpoint records one."""
    rows = []
    for (train_set, seed), run in runs.items():
        score = validation_score(run)
        with open(run / "results.csv", newline="") as fh:
            for record in csv.DictReader(fh):
                row = {k: v for k, v in record.items() if k in TEXT_COLUMNS}
                row.update({k: float(v) for k, v in record.items() if k not in TEXT_COLUMNS and v not in ("", None)})
                row.update(method=f"{train_set}_seed{seed}", n_pairs=int(row["n_pairs"]))
                if score is not None:
                    row["val_vessel_iou"] = score
                rows.append(row)
    return rows


def validation_score(run: Path) -> float | None:
    """The validation vessel IoU of a run's chosen checkpoint: the best score its ``ModelCheckpoint`` recorded in
    ``checkpoints/last.ckpt`` — what a user picks a training set by, since it needs no test labels. None when the
    run has no such checkpoint."""
    path = run / LAST_CHECKPOINT
    if not path.is_file():
        return None
    callbacks = torch.load(path, map_location="cpu", weights_only=False).get("callbacks", {})
    scores = [state.get("best_model_score") for state in callbacks.values()
              if isinstance(state, dict) and state.get("monitor") == "val/vessel_iou"]
    return next((float(s) for s in scores if s is not None), None)


def collect_runs(folders: str | Path | Sequence[str | Path]) -> list[dict]:
    """Every finished Table 5.1 run under ``folders`` (:func:`find_runs`) → its test rows (:func:`read_runs`)."""
    return read_runs(find_runs(folders))


def table51(rows: Sequence[dict]) -> list[dict]:
    """Rows of :func:`collect_runs` → one row per training set and pair set, named by the training set, with
    ``n_seeds``, the mean over seeds and (from 2 seeds) ``<metric>_std`` (:func:`~usflow.eval.statistics.merge_seeds`).
    Ordered as :data:`~usflow.data.segmentation_sets.TRAINING_SETS` (other sets after, by name), then ``all`` and
    the force bins in order."""
    merged = []
    for row in merge_seeds(rows):
        if "n_seeds" not in row:  # a training set with a single seed: merge_seeds passes it as it came
            row = {**row, "method": split_seed(row["method"])[0], "n_seeds": 1}
        merged.append(row)
    sets, pair_sets = {n: k for k, n in enumerate(TRAINING_SETS)}, {p: k for k, p in enumerate(PAIR_SETS)}
    return sorted(merged, key=lambda r: (sets.get(r["method"], len(sets)), r["method"],
                                         pair_sets.get(r["pair_set"], len(pair_sets)), r["pair_set"]))


def write_table51(rows: Sequence[dict], out_dir: str | Path) -> list[Path]:
    """:func:`table51` rows → ``table51.md/.csv`` (per training set: vessel IoU over all test images and in each
    force bin) and ``table51_classes.md/.csv`` (over all test images: vein IoU, artery IoU, vessel Dice). Markdown
    cells read "mean ± std" over seeds (the mean alone for one seed); the CSVs have ``train_set``, ``n_seeds`` and a
    ``<metric> <pair_set>`` and ``<metric> <pair_set> std`` column per cell. Returns the four paths."""
    by_force = [("val vessel IoU (2, 10 N)", "val_vessel_iou", "all"), ("vessel IoU, all", "vessel_iou", "all"),
                *[(name, "vessel_iou", name) for name in BIN_NAMES]]
    classes = [(SEGMENTATION_COLUMNS[m][0] + ", all", m, "all") for m in ("iou_vein", "iou_artery", "dice")]
    return [*_write_pivot(rows, Path(out_dir), "table51", by_force),
            *_write_pivot(rows, Path(out_dir), "table51_classes", classes)]


def _write_pivot(rows: Sequence[dict], out_dir: Path, stem: str, columns: list[tuple[str, str, str]]) -> list[Path]:
    """One row per training set (rows' ``method``, in order), one column per ``(header, metric, pair_set)``."""
    cells: dict[str, dict[str, dict]] = {}  # training set → pair set → row
    for row in rows:
        cells.setdefault(row["method"], {})[row["pair_set"]] = row
    header = ["training set", "seeds", *[c[0] for c in columns]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    csv_rows = []
    for name, by_set in cells.items():
        picked = [by_set.get(pair_set, {}) for _, _, pair_set in columns]
        n_seeds = next(iter(by_set.values())).get("n_seeds", 1)
        csv_rows.append([name, n_seeds, *[r.get(f"{m}{s}", "") for r, (_, m, _) in zip(picked, columns) for s in ("", "_std")]])
        means = [_mean_std(r, m) for r, (_, m, _) in zip(picked, columns)]
        lines.append("| " + " | ".join([name, str(n_seeds), *means]) + " |")
    header = ["train_set", "n_seeds", *[f"{m} {p}{s}" for _, m, p in columns for s in ("", " std")]]
    csv_path = write_csv_atomic(out_dir / f"{stem}.csv", header, csv_rows)
    md_path = write_text_atomic(out_dir / f"{stem}.md", "\n".join(lines) + "\n")
    return [md_path, csv_path]


def _mean_std(row: dict, metric: str) -> str:
    """A Markdown cell: "mean ± std" of ``metric`` in ``row`` (the mean alone without a std; empty without a mean)."""
    fmt = SEGMENTATION_COLUMNS[metric][1]
    mean, std = format_cell(row.get(metric), fmt), format_cell(row.get(f"{metric}_std"), fmt)
    return f"{mean} ± {std}" if mean and std else mean
