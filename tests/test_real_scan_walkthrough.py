"""The README's path for a real scan, in process: import a real ultrasound DICOM that pydicom's data package ships
(installed, nothing downloaded), register its frames with ``usflow.register``, read the label-free table."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from pydicom.data import get_testdata_file

import usflow
from usflow.cli.common import compose_config
from usflow.cli.evaluate import evaluate
from usflow.cli.importing import import_file
from usflow.data.format import read_dataset

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def test_import_register_and_evaluate_a_real_dicom_without_labels(tmp_path):
    source = get_testdata_file("OBXXXX1A_2frame.dcm")  # two palette-colour frames, 600 × 800
    root = import_file(compose_config(CONFIGS, "import", [f"src={source}", f"out_dir={tmp_path / 'scan'}"], tmp_path / "i"))
    (sequence,) = read_dataset(root).split("test")
    assert len(sequence) == 2 and sequence.has_region

    flow = usflow.register(sequence.load_image(0), sequence.load_image(1), method="farneback")
    assert flow.shape == (600, 800, 2) and np.isfinite(flow).all()

    out = tmp_path / "eval"
    evaluate(compose_config(CONFIGS, "eval", ["task=registration_unlabeled", f"data.root={root}",
                                              "rows=[identity,farneback]"], out))
    with open(out / "registration_unlabeled.csv") as fh:
        rows = {(r["method"], r["pair_set"]): r for r in csv.DictReader(fh)}
    assert abs(float(rows["identity", "all"]["ncc_gain"])) < 1e-6
    assert float(rows["farneback", "all"]["ncc_gain"]) > 0.1  # the flow explains part of the change between frames
    assert float(rows["farneback", "all"]["fb_error_px"]) > 0
