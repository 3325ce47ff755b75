"""``python eval.py task=segmentation``: thesis Table 5.1 from the runs of ``python train.py -m experiment=seg_table51``
— vessel IoU of the U-Net per training set, over all test images and per force bin, mean ± std over seeds — with
the IoU-by-force figure and Fig 5.8 (the masks that some training sets' networks predict on one test image)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from usflow.cli.common import log
from usflow.data.datasets import nearest_frame
from usflow.data.format import read_dataset
from usflow.eval.segmentation_figures import iou_by_force_figure, prediction_figure
from usflow.eval.segmentation_table import find_runs, read_runs, table51, write_table51
from usflow.segmentation import segment

__all__ = ["evaluate_segmentation", "prediction_panel"]

CHECKPOINT = Path("checkpoints") / "best.ckpt"  # a run's network, inside its folder


def evaluate_segmentation(cfg: DictConfig) -> list[dict]:
    """The runs under ``cfg.segmentation.runs`` → ``table51.md/.csv``, ``table51_classes.md/.csv`` and
    ``iou_by_force.png`` in ``cfg.paths.output_dir``, then ``fig58_prediction.png`` (:func:`prediction_panel`;
    skipped with a warning when a figure set has no run). Returns the :func:`~usflow.eval.segmentation_table.table51`
    rows."""
    settings = cfg.segmentation
    if settings.get("runs") is None:
        raise ValueError("segmentation.runs: expected the folder(s) of python train.py -m experiment=seg_table51 ... "
                         "(a path or a list of paths), got null")
    out_dir = Path(cfg.paths.output_dir)
    runs = find_runs(settings.runs)
    rows = table51(read_runs(runs))
    md = write_table51(rows, out_dir)[0]
    iou_by_force_figure(rows, out_dir / "iou_by_force.png")
    log.info("segmentation table: %s", md)
    print(md.read_text())
    sets, seed = list(settings.get("figure_sets", ["d2", "d2_d10_kvar"])), int(settings.get("figure_seed", 0))
    missing = [name for name in sets if (name, seed) not in runs or not (runs[name, seed] / CHECKPOINT).is_file()]
    if missing:
        log.warning("segmentation.figure_sets: no finished run with %s of %s at seed %d, fig58_prediction.png skipped",
                    CHECKPOINT, ", ".join(missing), seed)
    else:
        prediction_panel({name: runs[name, seed] / CHECKPOINT for name in sets}, settings.test_root,
                         float(settings.get("figure_force_n", 18.0)), out_dir / "fig58_prediction.png", seed=seed)
    print(f"outputs written to: {out_dir}")
    return rows


def prediction_panel(checkpoints: dict[str, Path], test_root: str | Path, force_n: float, path: Path, *,
                     seed: int) -> None:
    """Fig 5.8: each named checkpoint's prediction (networks of training seed ``seed``) on one test image, chosen by
    a fixed rule — the frame nearest ``force_n`` N of the first test sequence (by name) of the dataset at
    ``test_root``."""
    sequence = min(read_dataset(test_root).split("test"), key=lambda s: s.name)
    if not sequence.has_masks:
        raise ValueError(f"segmentation.test_root: expected a dataset with masks, {sequence.path} has none")
    frame = nearest_frame(sequence.require_forces(), force_n, tolerance=np.inf)
    image = sequence.load_image(frame)
    predictions = {name: segment(image, checkpoint=checkpoint) for name, checkpoint in checkpoints.items()}
    prediction_figure(image, sequence.load_mask(frame), predictions, path,
                      title=f"{sequence.name}, frame {int(sequence.frames[frame])} at "
                            f"{float(sequence.force_n[frame]):.1f} N, networks of seed {seed}")
