"""``python eval.py task=registration_unlabeled data.root=DIR``: every configured method on the consecutive frames
of a dataset's sequences, scored without ground truth (:mod:`usflow.eval.unlabeled`) — how registration is
compared on real clips (``python import.py``), and on simulated data by the same rules."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from hydra.utils import get_object, instantiate
from omegaconf import DictConfig

from usflow.baselines.base import Registrar
from usflow.cli.common import log
from usflow.data.format import SequenceInfo, read_dataset
from usflow.data.resample import resize_images, resize_masks
from usflow.eval.tables import summarise, write_tables
from usflow.eval.unlabeled import evaluate_unlabeled_sequence

__all__ = ["UNLABELED_COLUMNS", "evaluate_unlabeled", "unlabeled_methods", "method_conditions", "load_sequence"]

UNLABELED_COLUMNS = {
    "ncc_gain": ("NCC gain", "{:.4f}"),
    "ssim_gain": ("SSIM gain", "{:.4f}"),
    "fb_error_px": ("FB error px", "{:.3f}"),
    "n_identical": ("identical pairs", "{}"),
    "identical_px": ("‖u‖ identical px", "{:.3f}"),
    "n_windows": ("chains", "{}"),
    "drift_px": ("chain drift px", "{:.3f}"),
    "folding_pct": ("folding %", "{:.2f}"),
    "ms_per_pair": ("ms/pair", "{:.1f}"),
}


def evaluate_unlabeled(cfg: DictConfig) -> list[dict]:
    """Each method of :func:`unlabeled_methods` on every sequence of ``cfg.unlabeled.split`` of ``cfg.data.root``;
    writes ``registration_unlabeled.md/.csv`` in ``cfg.paths.output_dir``, one row per method and sequence and an
    ``all`` row per method (every pair of the split), prints it; returns the rows."""
    root = cfg.data.get("root")
    if root is None:
        raise ValueError("data.root: task=registration_unlabeled needs a dataset folder "
                         "(e.g. python import.py src=FILE out_dir=DIR)")
    settings = cfg.unlabeled
    out_dir = Path(cfg.paths.output_dir)
    sequences = read_dataset(root).split(settings.split)
    for seq in sequences:
        if len(seq) < 2:
            log.info("registration_unlabeled: leaving out %s (one frame, no pair)", seq.name)
    sequences = [seq for seq in sequences if len(seq) >= 2]
    if not sequences:
        raise ValueError(f"data.root: no sequence of {root}'s split {settings.split!r} has two frames; expected clips")
    methods = unlabeled_methods(cfg)
    results: dict[str, dict[str, dict[str, list]]] = {name: {} for name in methods}  # method → sequence → metric
    for seq in sequences:
        frames, region = load_sequence(seq, settings.get("image_size"))
        for name, net in methods.items():
            log.info("registration_unlabeled: %s on %s (%d frames)", name, seq.name, len(frames))
            results[name][seq.name] = evaluate_unlabeled_sequence(
                net, frames, region, chain_length=int(settings.chain_length), progress=f"{name} {seq.name}")
    rows = [row for name, by_sequence in results.items() for row in _rows(name, by_sequence)]
    md, _ = write_tables(rows, out_dir, "registration_unlabeled", UNLABELED_COLUMNS)
    print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return rows


def _rows(method: str, by_sequence: dict[str, dict[str, list]]) -> list[dict]:
    """One method's rows: each sequence and ``all`` (their pairs pooled), with the counts of identical pairs and
    chain windows."""
    pooled = defaultdict(list)
    for values in by_sequence.values():
        for key, v in values.items():
            pooled[key].extend(v)
    rows = summarise(method, {**by_sequence, "all": dict(pooled)})
    for row, values in zip(rows, [*by_sequence.values(), pooled]):
        row.update(n_identical=len(values["identical_px"]), n_windows=len(values["drift_px"]))
    return rows


def unlabeled_methods(cfg: DictConfig) -> dict[str, Registrar]:
    """The registrars to compare, by table name: ``cfg.rows`` of ``cfg.methods`` (all of them when null, less
    those that need more than the images, e.g. the force-indexed mean-field prior) and every ``cfg.ckpt_path``."""
    from usflow.cli.evaluate import checkpoint_tasks, chosen_rows

    names = []
    for name in chosen_rows(cfg):
        conditions = method_conditions(cfg.methods[name])
        if not conditions:
            names.append(name)
        elif cfg.get("rows"):
            raise ValueError(f"rows: {name!r} needs {', '.join(conditions)} besides the images; "
                             "task=registration_unlabeled registers images only")
        else:
            log.info("registration_unlabeled: leaving out %s (it needs %s)", name, ", ".join(conditions))
    tasks = [instantiate(cfg.methods[name]) for name in names]
    tasks += checkpoint_tasks(cfg)
    methods: dict[str, Registrar] = {}
    for task in tasks:
        if task.name in methods:
            raise ValueError(f"methods: two methods are named {task.name!r}; expected distinct names")
        if task.net.conditions:
            raise ValueError(f"ckpt_path: {task.name!r} needs {', '.join(task.net.conditions)} besides the images; "
                             "task=registration_unlabeled registers images only")
        methods[task.name] = task.net.eval()
    return methods


def method_conditions(method_cfg: DictConfig) -> tuple[str, ...]:
    """What a configured method's net takes besides the images (its class's ``conditions``, a pipeline's stages'
    too), read from the ``_target_`` names without instantiating anything: fitting a prior reads a whole dataset."""
    def of(net) -> tuple[str, ...]:
        target = get_object(net._target_)
        owner = getattr(target, "__self__", target)  # a classmethod constructor (MeanFieldPrior.fit_on): its class
        return (*getattr(owner, "conditions", ()), *(c for stage in net.get("stages") or () for c in of(stage)))

    return tuple(dict.fromkeys(of(method_cfg.net)))


def load_sequence(seq: SequenceInfo, image_size: int | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
    """A sequence's frames ``(T, 1, H, W)`` float in [0, 1] and imaging region ``(H, W)`` bool (None without
    ``region.png``); with ``image_size``, resampled to that height (frames by area, the region nearest)."""
    frames = torch.from_numpy(np.stack([seq.load_image(i) for i in range(len(seq))]))[:, None]
    region = torch.from_numpy(seq.load_region()) if seq.has_region else None
    if image_size is not None:
        frames = resize_images(frames, int(image_size))
        region = None if region is None else resize_masks(region[None], int(image_size))[0]
    return frames, region
