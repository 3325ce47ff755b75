"""Synthesis metrics and tables: PSNR (with its 8-bit ceiling), vessel IoU, force columns, the per-force tables."""

import csv
import math

import numpy as np
import pytest
import torch

from usflow.eval.synthesis import PSNR_CEILING_DB, force_columns, psnr, synthesis_metrics, write_force_tables
from usflow.synthesis import Synthesis


def test_psnr_of_a_known_error_and_of_identical_images():
    a = torch.full((2, 1, 16, 16), 0.5)
    assert psnr(a, a + 0.1).tolist() == pytest.approx([20.0, 20.0], abs=1e-3)  # 10 log10(1 / 0.01)
    assert psnr(a, a).tolist() == pytest.approx([PSNR_CEILING_DB] * 2) and PSNR_CEILING_DB == pytest.approx(58.92, abs=0.01)


def test_metrics_per_frame_and_iou_nan_without_vessels():
    images = torch.rand(3, 1, 16, 16)
    masks = torch.zeros(3, 16, 16, dtype=torch.int64)
    masks[:2, 4:8, 4:8] = 1
    generated = masks.clone()
    generated[1, 4:8, 4:6] = 0  # half the vessel
    synthesis = Synthesis(forces=torch.tensor([4.0, 6.0, 8.0]), images=images, flows=torch.zeros(3, 2, 16, 16), masks=generated)
    out = synthesis_metrics(synthesis, images, masks)
    assert out["ssim"].tolist() == pytest.approx([1.0] * 3, abs=1e-5)
    iou = out["vessel_iou"].tolist()
    assert iou[:2] == pytest.approx([1.0, 0.5]) and math.isnan(iou[2])
    with pytest.raises(ValueError, match="generated shape"):
        synthesis_metrics(synthesis, images[:2], masks[:2])


def test_force_columns_take_the_nearest_frame_within_the_tolerance():
    forces = np.array([2.0, 2.5, 4.4, 10.4, 13.6])
    assert force_columns(forces, [2, 4, 6, 10, 14], 1.0) == {2.0: 0, 4.0: 2, 10.0: 3, 14.0: 4}


def test_force_tables_have_a_column_per_force_and_the_band_mean(tmp_path):
    values = {"a": {4.0: {"ssim": [0.5, 0.7]}, 16.0: {"ssim": [0.2]}, 22.0: {"ssim": [0.4]}},
              "b": {4.0: {"ssim": [0.9]}}}
    md, csv_path = write_force_tables(values, tmp_path, highlight=(16, 22))
    lines = md.read_text().splitlines()
    assert "| method | 4 N | 16 N | 22 N | mean 16–22 N |" in lines
    assert "| a | 0.600 | 0.200 | 0.400 | 0.300 |" in lines and "| b | 0.900 |  |  |  |" in lines
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    first = rows[0]
    assert (first["method"], float(first["force_n"]), first["metric"], int(first["n_locations"])) == ("a", 4.0, "ssim", 2)
    assert float(first["mean"]) == pytest.approx(0.6) and float(first["std"]) == pytest.approx(0.1)
