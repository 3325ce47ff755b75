"""The dataset format: round trip, and one clear line for every malformed dataset."""

import csv
import json

import numpy as np
import pytest
from PIL import Image

from usflow.data.format import DatasetFormatError, read_dataset, write_sequence

from ..conftest import TINY_FORCES, TINY_SIZE


def test_round_trip(tiny_dataset):
    ds = read_dataset(tiny_dataset)
    assert ds.info.image_size == (TINY_SIZE, TINY_SIZE)
    assert sorted(ds.sequences) == ["test", "train", "val"]
    seq = ds.split("train")[0]
    np.testing.assert_allclose(seq.force_n, TINY_FORCES)
    assert seq.has_masks and seq.has_flow and seq.needle_tips is None
    img = seq.load_image(3)
    assert img.dtype == np.float32 and img.shape == (TINY_SIZE, TINY_SIZE) and 0 <= img.min() <= img.max() <= 1
    assert seq.load_flow(0).shape == (TINY_SIZE, TINY_SIZE, 2) and not seq.load_flow(0).any()
    assert set(np.unique(seq.load_mask(2))) <= {0, 1}


def _first_seq(root):
    return root / "train" / "seq_00"


def test_missing_frame_names_the_file(tiny_dataset):
    (_first_seq(tiny_dataset) / "frames" / "000003.png").unlink()
    with pytest.raises(DatasetFormatError, match=r"seq_00/frames/000003\.png: missing"):
        read_dataset(tiny_dataset)


def test_mixed_image_sizes_are_refused(tiny_dataset):
    Image.fromarray(np.zeros((32, 32), np.uint8)).save(_first_seq(tiny_dataset) / "frames" / "000001.png")
    with pytest.raises(DatasetFormatError, match=r"000001\.png: image is 32x32, dataset.json says 64x64"):
        read_dataset(tiny_dataset)


def test_color_image_is_refused(tiny_dataset):
    Image.fromarray(np.zeros((64, 64, 3), np.uint8)).save(_first_seq(tiny_dataset) / "frames" / "000002.png")
    with pytest.raises(DatasetFormatError, match="8-bit grayscale"):
        read_dataset(tiny_dataset)


def _rewrite_meta(root, header, rows):
    with open(_first_seq(root) / "meta.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def test_missing_force_column(tiny_dataset):
    _rewrite_meta(tiny_dataset, ["frame", "time_s"], [[i, 0.1 * i] for i in range(6)])
    with pytest.raises(DatasetFormatError, match=r"meta\.csv: missing column\(s\) force_n"):
        read_dataset(tiny_dataset)


def test_non_numeric_force(tiny_dataset):
    _rewrite_meta(tiny_dataset, ["frame", "force_n"], [[0, 2.0], [1, "heavy"]])
    with pytest.raises(DatasetFormatError, match=r"meta\.csv: line 3: force_n='heavy' is not a number"):
        read_dataset(tiny_dataset)


def test_bad_flow_file(tiny_dataset):
    np.save(_first_seq(tiny_dataset) / "flow" / "000004.npy", np.zeros((64, 64, 2), np.float64))
    with pytest.raises(DatasetFormatError, match=r"000004\.npy: expected float32"):
        read_dataset(tiny_dataset)


def test_bad_dataset_json(tiny_dataset):
    (tiny_dataset / "dataset.json").write_text(json.dumps({"image_size": [64], "pixel_spacing_mm": 0.2}))
    with pytest.raises(DatasetFormatError, match=r"dataset\.json: 'image_size' must be \[H, W\]"):
        read_dataset(tiny_dataset)
    (tiny_dataset / "dataset.json").unlink()
    with pytest.raises(DatasetFormatError, match=r"dataset\.json: missing"):
        read_dataset(tiny_dataset)


def test_needle_csv_is_read(tiny_dataset):
    (_first_seq(tiny_dataset) / "needle.csv").write_text("frame,tip_x,tip_y\n2,10.5,20\n")
    seq = read_dataset(tiny_dataset).split("train")[0]
    np.testing.assert_allclose(seq.needle_tips[2], (10.5, 20))
    assert np.isnan(seq.needle_tips[0]).all()


def test_write_sequence_never_overwrites(tiny_dataset):
    with pytest.raises(FileExistsError, match="refusing to overwrite"):
        write_sequence(_first_seq(tiny_dataset), [np.zeros((64, 64), np.uint8)], [2.0])


def test_unknown_split_is_named(tiny_dataset):
    with pytest.raises(DatasetFormatError, match="no split 'holdout'"):
        read_dataset(tiny_dataset).split("holdout")
