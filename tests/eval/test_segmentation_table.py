"""Table 5.1 from fake seg_table51 run folders: collection, seeds merged (against hand-computed means and spreads),
the pivot tables' cells, the runs skipped or refused, the figures, and ``eval.py task=segmentation`` end to end with
real (tiny, untrained) U-Net checkpoints on the tiny dataset."""

import csv
import logging
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from usflow.cli import segmentation as segmentation_cli
from usflow.cli.evaluate import evaluate
from usflow.data.format import read_dataset
from usflow.eval.segmentation import SEGMENTATION_COLUMNS
from usflow.eval.segmentation_figures import iou_by_force_figure, label_overlay, prediction_figure
from usflow.eval.segmentation_table import BIN_NAMES, collect_runs, table51, write_table51
from usflow.eval.tables import write_tables
from usflow.models.unet import VesselSegmenter
from usflow.segmentation import segment

from ..conftest import write_tiny_dataset

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
PAIR_SETS = ("all", *BIN_NAMES)
# training set, seed → vessel IoU per pair set (all, 2–6, 8–12, 14–18, 20–22 N); vein IoU = IoU − 0.1,
# artery IoU = IoU − 0.2, Dice = IoU + 0.1
RUNS = {
    ("d2_d10_kvar", 0): (0.80, 0.90, 0.85, 0.75, 0.70),
    ("d2", 1): (0.70, 0.90, 0.75, 0.65, 0.50),
    ("d2", 0): (0.60, 0.80, 0.65, 0.55, 0.40),
    ("d2_d10_kvar", 1): (0.84, 0.92, 0.87, 0.79, 0.78),
    ("d2", 2): (0.80, 1.00, 0.85, 0.75, 0.60),
    ("custom", 0): (0.50, 0.60, 0.55, 0.45, 0.40),  # not a TRAINING_SETS name; a two-class net (no vein/artery)
}


def _write_run(folder: Path, train_set: str | None, seed: int, iou=None) -> Path:
    """A run folder as train.py writes it: config.yaml (with Hydra's .hydra/ copy), and results.csv unless ``iou``
    is None (an unfinished run)."""
    data = {} if train_set is None else {"train_set": train_set}
    cfg = OmegaConf.create({"seed": seed, "data": data, "model": {"name": "unet"}})
    (folder / ".hydra").mkdir(parents=True)
    OmegaConf.save(cfg, folder / "config.yaml")
    OmegaConf.save(cfg, folder / ".hydra" / "config.yaml")
    if iou is not None:
        rows = []
        for pair_set, value in zip(PAIR_SETS, iou):
            row = {"method": "unet", "pair_set": pair_set, "n_pairs": 24 if pair_set == "all" else 6,
                   "vessel_iou": value, "dice": value + 0.1, "force": 12.0}
            if train_set != "custom":
                row.update(iou_vein=value - 0.1, iou_artery=value - 0.2)
            rows.append(row)
        write_tables(rows, folder, "results", SEGMENTATION_COLUMNS)
    return folder


@pytest.fixture
def multirun(tmp_path) -> Path:
    root = tmp_path / "multirun"
    for k, ((train_set, seed), iou) in enumerate(RUNS.items()):
        _write_run(root / str(k), train_set, seed, iou)
    return root


def test_runs_are_read_back_named_by_training_set_and_seed(multirun):
    rows = collect_runs(str(multirun))
    assert len(rows) == len(RUNS) * len(PAIR_SETS)
    by_key = {(r["method"], r["pair_set"]): r for r in rows}
    row = by_key["d2_seed1", "8–12 N"]
    assert row["n_pairs"] == 6 and isinstance(row["n_pairs"], int)
    assert row["vessel_iou"] == pytest.approx(0.75) and row["iou_artery"] == pytest.approx(0.55)
    assert "iou_vein" not in by_key["custom_seed0", "all"]  # a column the run did not write stays absent
    assert collect_runs([multirun / "1", multirun / "2"]) == [r for r in rows if r["method"] in ("d2_seed1", "d2_seed0")]


def test_seeds_merge_into_mean_and_spread_in_training_set_order(multirun):
    rows = table51(collect_runs(multirun))
    assert [(r["method"], r["pair_set"]) for r in rows] == [(m, p) for m in ("d2", "d2_d10_kvar", "custom") for p in PAIR_SETS]
    d2, kvar, custom = rows[0], rows[len(PAIR_SETS)], rows[2 * len(PAIR_SETS)]
    assert d2["n_seeds"] == 3 and d2["n_pairs"] == 24
    assert d2["vessel_iou"] == pytest.approx(0.70) and d2["vessel_iou_std"] == pytest.approx(0.10)  # 0.6, 0.7, 0.8
    assert kvar["n_seeds"] == 2 and kvar["vessel_iou"] == pytest.approx(0.82)
    assert kvar["vessel_iou_std"] == pytest.approx(0.02 * np.sqrt(2))  # 0.80, 0.84: sample std
    assert kvar["iou_artery"] == pytest.approx(0.62) and kvar["dice_std"] == pytest.approx(0.02 * np.sqrt(2))
    assert custom["n_seeds"] == 1 and custom["vessel_iou"] == 0.5 and "vessel_iou_std" not in custom


def test_pivot_tables_have_one_row_per_training_set(multirun, tmp_path):
    paths = write_table51(table51(collect_runs(multirun)), tmp_path / "out")
    assert [p.name for p in paths] == ["table51.md", "table51.csv", "table51_classes.md", "table51_classes.csv"]
    lines = paths[0].read_text().splitlines()
    assert lines[0] == ("| training set | seeds | val vessel IoU (2, 10 N) | vessel IoU, all | 2–6 N | 8–12 N | 14–18 N "
                        "| 20–22 N |")
    # d2 per bin: (0.8, 0.9, 1.0), (0.65, 0.75, 0.85), (0.55, 0.65, 0.75), (0.4, 0.5, 0.6): std 0.1 each
    assert lines[2] == "| d2 | 3 |  | 0.700 ± 0.100 | 0.900 ± 0.100 | 0.750 ± 0.100 | 0.650 ± 0.100 | 0.500 ± 0.100 |"
    assert lines[3] == "| d2_d10_kvar | 2 |  | 0.820 ± 0.028 | 0.910 ± 0.014 | 0.860 ± 0.014 | 0.770 ± 0.028 | 0.740 ± 0.057 |"
    assert lines[4] == "| custom | 1 |  | 0.500 | 0.600 | 0.550 | 0.450 | 0.400 |" and len(lines) == 5
    with open(paths[1], newline="") as fh:
        table = {r["train_set"]: r for r in csv.DictReader(fh)}
    assert float(table["d2_d10_kvar"]["vessel_iou 20–22 N"]) == pytest.approx(0.74)
    assert float(table["d2_d10_kvar"]["vessel_iou 20–22 N std"]) == pytest.approx(0.04 * np.sqrt(2))
    assert table["custom"]["n_seeds"] == "1" and table["custom"]["vessel_iou all std"] == ""
    classes = paths[2].read_text().splitlines()
    assert classes[0] == "| training set | seeds | vein IoU, all | artery IoU, all | vessel Dice, all |"
    assert classes[2] == "| d2 | 3 | 0.600 ± 0.100 | 0.500 ± 0.100 | 0.800 ± 0.100 |"
    assert classes[4] == "| custom | 1 |  |  | 0.600 |"  # a two-class net has no vein or artery IoU


def _checkpoint_record(run: Path, score: float) -> None:
    """checkpoints/last.ckpt as Lightning writes it: the ModelCheckpoint states under "callbacks"."""
    (run / "checkpoints").mkdir()
    callbacks = {"ModelCheckpoint{'monitor': 'val/vessel_iou'}": {"monitor": "val/vessel_iou", "best_model_score": torch.tensor(score)},
                 "ModelCheckpoint{'monitor': None}": {"monitor": None, "best_model_score": None}}
    torch.save({"callbacks": callbacks, "global_step": 600}, run / "checkpoints" / "last.ckpt")


def test_the_validation_score_of_each_run_enters_the_table(multirun, tmp_path):
    for k, score in ((1, 0.90), (2, 0.80), (4, 0.85)):  # the three d2 seeds
        _checkpoint_record(multirun / str(k), score)
    rows = table51(collect_runs(multirun))
    d2 = next(r for r in rows if r["method"] == "d2" and r["pair_set"] == "all")
    assert d2["val_vessel_iou"] == pytest.approx(0.85) and d2["val_vessel_iou_std"] == pytest.approx(0.05)
    assert all("val_vessel_iou" not in r for r in rows if r["method"] != "d2")
    lines = write_table51(rows, tmp_path)[0].read_text().splitlines()
    assert lines[2].startswith("| d2 | 3 | 0.850 ± 0.050 | 0.700 ± 0.100 |")


def test_unfinished_and_foreign_runs_are_skipped_with_a_warning(multirun, caplog):
    unfinished = _write_run(multirun / "9", "d10", 0)
    foreign = _write_run(multirun / "other" / "run", None, 0, RUNS["d2", 0])
    with caplog.at_level(logging.WARNING, logger="usflow"):
        rows = collect_runs(multirun)
    assert {r["method"] for r in rows} == {f"{t}_seed{s}" for t, s in RUNS}
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 2  # none for Hydra's .hydra/config.yaml copies: they are not runs
    assert str(unfinished) in warnings[0] and "results.csv" in warnings[0]
    assert str(foreign) in warnings[1] and "data.train_set" in warnings[1]


def test_a_training_set_and_seed_run_twice_or_no_run_is_an_error(multirun, tmp_path):
    twice = _write_run(tmp_path / "again" / "0", "d2", 1, RUNS["d2", 1])
    with pytest.raises(ValueError, match="two runs of train_set=d2 seed=1") as error:
        collect_runs([multirun, tmp_path / "again"])
    assert str(multirun / "1") in str(error.value) and str(twice) in str(error.value)
    empty = tmp_path / "empty"
    _write_run(empty / "0", "d2", 0)
    with pytest.raises(ValueError, match=f"no finished run .* under {re.escape(str(empty))}"):
        collect_runs(empty)


def test_label_overlay_tints_veins_blue_and_arteries_red():
    grey = torch.full((3, 2, 2), 0.4)
    out = label_overlay(grey, torch.tensor([[0, 1], [2, 0]]))
    torch.testing.assert_close(out[:, 0, 0], grey[:, 0, 0])
    torch.testing.assert_close(out[:, 0, 1], torch.tensor([0.3, 0.45, 0.7]))  # halfway to (0.2, 0.5, 1.0)
    torch.testing.assert_close(out[:, 1, 0], torch.tensor([0.7, 0.325, 0.3]))  # halfway to (1.0, 0.25, 0.2)


def test_figures_are_written(multirun, tmp_path):
    truth = np.zeros((16, 16), dtype=np.uint8)
    truth[4:8, 4:8] = 1
    predictions = {"d2": np.roll(truth, 2, axis=1), "d2_d10_kvar": truth.copy()}
    prediction_figure(np.random.default_rng(0).random((16, 16)), truth, predictions, tmp_path / "fig58.png", title="t")
    iou_by_force_figure(table51(collect_runs(multirun)), tmp_path / "iou_by_force.png")
    for name in ("fig58.png", "iou_by_force.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="labels of its shape"):
        prediction_figure(np.zeros((8, 8)), truth, predictions, tmp_path / "bad.png")


def _save_segmenter(run: Path, seed: int) -> None:
    torch.manual_seed(seed)
    net = VesselSegmenter(channels=[8, 16], num_res_units=1)
    (run / "checkpoints").mkdir()
    torch.save({"segmenter": {"target": "usflow.models.unet.VesselSegmenter", "kwargs": net.config, "image_size": None},
                "state_dict": {"net." + k: v for k, v in net.state_dict().items()}}, run / "checkpoints" / "best.ckpt")


def test_eval_task_segmentation_writes_the_tables_and_figures(tmp_path, monkeypatch, caplog):
    runs = tmp_path / "multirun"
    for k, (train_set, seed) in enumerate([("d2", 0), ("d2", 1), ("d2_d10_kvar", 0)]):
        _write_run(runs / str(k), train_set, seed, RUNS.get((train_set, seed)))
    _save_segmenter(runs / "0", 0)
    _save_segmenter(runs / "2", 1)
    data = write_tiny_dataset(tmp_path / "tiny")  # one test sequence, forces 2, 4, …, 12 N
    settings = OmegaConf.merge(OmegaConf.load(CONFIGS / "eval.yaml").segmentation,  # the shipped figure defaults
                               {"runs": [str(runs)], "test_root": str(data)})
    cfg = OmegaConf.create({"task": "segmentation", "seed": 0, "paths": {"output_dir": str(tmp_path / "out")},
                            "segmentation": settings})
    shown = {}

    def capture(image, truth, predictions, path, title=None):
        shown.update(image=image, truth=truth, predictions=predictions)
        prediction_figure(image, truth, predictions, path, title)

    monkeypatch.setattr(segmentation_cli, "prediction_figure", capture)
    rows = evaluate(cfg)
    out = tmp_path / "out"
    assert [(r["method"], r["n_seeds"]) for r in rows if r["pair_set"] == "all"] == [("d2", 2), ("d2_d10_kvar", 1)]
    assert (out / "table51.md").read_text().splitlines()[2].startswith("| d2 | 2 |  | 0.650 ± 0.071 |")
    for name in ("table51.csv", "table51_classes.md", "table51_classes.csv"):
        assert (out / name).stat().st_size > 0
    for name in ("iou_by_force.png", "fig58_prediction.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    (sequence,) = read_dataset(data).split("test")
    np.testing.assert_array_equal(shown["image"], sequence.load_image(5))  # 12 N: the frame nearest 18 N
    np.testing.assert_array_equal(shown["truth"], sequence.load_mask(5))
    assert list(shown["predictions"]) == ["d2", "d2_d10_kvar"]
    np.testing.assert_array_equal(shown["predictions"]["d2_d10_kvar"],
                                  segment(sequence.load_image(5), checkpoint=runs / "2" / "checkpoints" / "best.ckpt"))
    assert not np.array_equal(shown["predictions"]["d2"], shown["predictions"]["d2_d10_kvar"])  # two networks

    first = (out / "table51.md").read_text()
    with pytest.raises(FileExistsError, match=r"paths.output_dir=.*out: holds another run's outputs \(table51.md\)"):
        evaluate(cfg)  # into the same folder: refused, the first results kept
    assert (out / "table51.md").read_text() == first
    cfg.paths.output_dir = str(tmp_path / "again")
    cfg.segmentation.figure_seed = 1  # d2_d10_kvar has no seed-1 run, d2's has no checkpoint
    with caplog.at_level(logging.WARNING, logger="usflow"):
        evaluate(cfg)
    again = tmp_path / "again"
    assert not (again / "fig58_prediction.png").exists() and (again / "table51.md").is_file()
    assert "d2, d2_d10_kvar at seed 1" in caplog.text and "fig58_prediction.png skipped" in caplog.text
    cfg.segmentation.runs = None
    cfg.paths.output_dir = str(tmp_path / "third")
    with pytest.raises(ValueError, match="segmentation.runs: expected the folder"):
        evaluate(cfg)
