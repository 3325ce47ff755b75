"""``python eval.py task=registration``: every configured method on the test pair sets, one table."""

from __future__ import annotations

import importlib
from collections import defaultdict
from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig

from usflow.cli.common import build_trainer, log
from usflow.cli.run_folders import require_unused
from usflow.data.generate import recorded_simulator_version
from usflow.eval.metrics import registration_metrics
from usflow.eval.statistics import merge_seeds, split_seed
from usflow.eval.tables import DIFFERENCE_COLUMNS, difference_rows, summarise, write_tables
from usflow.registration import load_registrar, read_checkpoint
from usflow.tasks.registration import RegistrationTask

# the tasks other than registration → the function that runs each (module, name), imported when it runs
OTHER_TASKS = {
    "registration_unlabeled": ("usflow.cli.unlabeled", "evaluate_unlabeled"),
    "respiratory": ("usflow.cli.applications", "evaluate_respiratory"),
    "needle": ("usflow.cli.applications", "evaluate_needle"),
    "synthesis": ("usflow.cli.synthesis", "evaluate_synthesis"),
    "segmentation": ("usflow.cli.segmentation", "evaluate_segmentation"),
}
TASKS = ("registration", *OTHER_TASKS)


def evaluate(cfg: DictConfig) -> list[dict]:
    """Test each method of ``cfg.methods`` on ``cfg.data``'s test sets; write ``<task>.md/.csv`` and
    ``<task>_differences.md/.csv`` (:func:`write_results`); return the first table's rows. ``task=respiratory`` and
    ``task=needle`` run the video applications instead (:mod:`usflow.cli.applications`), ``task=synthesis`` the
    force-conditioned synthesis (:mod:`usflow.cli.synthesis`), ``task=segmentation`` Table 5.1 from trained
    segmentation runs (:mod:`usflow.cli.segmentation`), ``task=registration_unlabeled`` the label-free comparison on
    a dataset's clips (:mod:`usflow.cli.unlabeled`)."""
    if cfg.task not in TASKS:
        raise ValueError(f"task={cfg.task!r}: expected one of {', '.join(TASKS)}")
    require_unused(cfg.paths.output_dir, None)  # before any work: an earlier run's tables are never written over
    L.seed_everything(cfg.seed, workers=True)
    if cfg.task in OTHER_TASKS:
        module, function = OTHER_TASKS[cfg.task]
        return getattr(importlib.import_module(module), function)(cfg)
    out_dir = Path(cfg.paths.output_dir)
    datamodule = instantiate(cfg.data)
    tasks = [instantiate(cfg.methods[name]) for name in chosen_rows(cfg)]
    datamodule.setup()
    version = recorded_simulator_version(datamodule.test_dataset.info)
    tasks += checkpoint_tasks(cfg, simulator_version=version)
    results = {}  # method → pair set → metric → per-pair values
    for task in tasks:
        log.info("evaluating %s", task.name)
        trainer = build_trainer(cfg)
        trainer.test(task, datamodule=datamodule, ckpt_path=None, verbose=False)
        if task.name in results:
            raise ValueError(f"methods: two methods are named {task.name!r}; expected distinct names (seeds: <name>_seed<k>)")
        results[task.name] = task.test_results
    return write_results(results, datamodule, out_dir, task=cfg.task, compare_to=cfg.get("compare_to"))


def chosen_rows(cfg: DictConfig) -> list[str]:
    """The configured methods to run: ``cfg.rows`` (names in ``cfg.methods``; ``[]``: none, only the checkpoints),
    or all of them when it is null."""
    rows = list(cfg.methods if cfg.get("rows") is None else cfg.rows)
    if not rows and not cfg.get("ckpt_path"):
        raise ValueError("rows=[]: no configured method and no ckpt_path; expected method names or a checkpoint to evaluate")
    unknown = [name for name in rows if name not in cfg.methods]
    if unknown:
        raise ValueError(f"rows: {unknown[0]!r} is not a configured method; expected names among {', '.join(cfg.methods)}")
    return rows


def write_results(results: dict, datamodule, out_dir: Path, *, task: str, compare_to: str | None) -> list[dict]:
    """The tables of ``results[method][pair_set][metric]`` (per-pair lists with ``sequence`` names):
    ``<task>.md/.csv``, one row per method and pair set (the ground-truth row added, training seeds merged,
    :func:`usflow.eval.statistics.merge_seeds`), and ``<task>_differences.md/.csv``, every method's EPE minus
    ``compare_to``'s over locations (skipped when that method is absent). Prints both; returns the first's rows."""
    spacing = dataset_pixel_spacing(datamodule)
    rows = [row for name, values in results.items() for row in summarise(name, values, pixel_spacing_mm=spacing)]
    rows = merge_seeds(rows + ground_truth_rows(datamodule, pixel_spacing_mm=spacing))
    md, _ = write_tables(rows, out_dir, task)
    print(md.read_text())
    if compare_to in results:
        md, _ = write_tables(difference_rows(results, compare_to), out_dir, f"{task}_differences", DIFFERENCE_COLUMNS)
        print(md.read_text())
    else:
        log.info("compare_to=%s: not among the methods, no differences table", compare_to)
    print(f"outputs written to: {out_dir}")
    return rows


def dataset_pixel_spacing(datamodule) -> float:
    """The test split's pixel spacing (its ``dataset.json``), mm per px."""
    datamodule.setup()
    return float(datamodule.test_dataset.info.pixel_spacing_mm)


def ground_truth_rows(datamodule, *, pixel_spacing_mm: float | None = None) -> list[dict]:
    """The "ground truth" row: metrics of the true flow itself — the ceiling of SSIM / IoU that
    speckle decorrelation and out-of-plane motion leave (EPE 0 by definition). Empty without flows."""
    results = {}
    for name, loader in zip(datamodule.test_set_names, datamodule.test_dataloader()):
        values = defaultdict(list)
        for batch in loader:
            if "flow" not in batch:
                return []
            for key, v in registration_metrics(batch, batch["flow"]).items():
                values[key].extend(v.tolist())
            values["sequence"].extend(batch["sequence"])
        results[name] = dict(values)
    return summarise("ground truth", results, pixel_spacing_mm=pixel_spacing_mm)


def checkpoint_tasks(cfg: DictConfig, *, simulator_version: int | None = None) -> list[RegistrationTask]:
    """One :func:`checkpoint_task` per ``cfg.ckpt_path``, named by ``cfg.ckpt_names`` when given (one name per
    checkpoint, e.g. ``uraft_us_seed1``, ``uraft_us_seed2``: the table merges training seeds into one row)."""
    paths, names = as_list(cfg.get("ckpt_path")), as_list(cfg.get("ckpt_names"))
    if names and len(names) != len(paths):
        raise ValueError(f"ckpt_names: expected one name per ckpt_path ({len(paths)}), got {len(names)}")
    return [checkpoint_task(path, num_iters=cfg.get("ckpt_num_iters"), simulator_version=simulator_version, name=name)
            for path, name in zip(paths, names or [None] * len(paths))]


def checkpoint_task(path: str, *, num_iters: int | None = None, simulator_version: int | None = None,
                    name: str | None = None) -> RegistrationTask:
    """A test-only task around the network of a training checkpoint, named ``name`` or, when ``None``, as it was
    trained (``num_iters``: RAFT iterations at test, ``None`` = as trained). When the test data comes from
    simulator ``simulator_version`` and the network was trained on another one (weights that record none predate
    the versions: simulator 1), the name says so, before a seed suffix so that seeds still merge."""
    ckpt = read_checkpoint(path)
    name = name or ckpt.get("hyper_parameters", {}).get("name", Path(path).stem)
    trained_on = ckpt.get("simulator_version", 1)
    if simulator_version is not None and trained_on != simulator_version:
        base, seed = split_seed(name)
        name = f"{base} (trained on phantom v{trained_on}){seed}"
    return RegistrationTask(load_registrar(path, num_iters=num_iters), name=name)


def as_list(value) -> list[str]:
    if value is None:
        return []
    return [str(value)] if isinstance(value, (str, Path)) else [str(v) for v in value]
