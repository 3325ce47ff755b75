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


def test_palette_image_is_refused(tiny_dataset):  # RGB and 16-bit frames are converted: tests/test_bad_input.py
    Image.fromarray(np.zeros((64, 64), np.uint8)).convert("P").save(_first_seq(tiny_dataset) / "frames" / "000002.png")
    with pytest.raises(DatasetFormatError, match="000002.png: expected 8-bit grayscale.*got mode 'P'"):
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


def test_needle_tip_outside_the_image_names_the_file(tiny_dataset):
    (_first_seq(tiny_dataset) / "needle.csv").write_text("frame,tip_x,tip_y\n1,10,20\n2,70.5,20\n")
    with pytest.raises(DatasetFormatError, match=r"seq_00/needle\.csv: line 3: tip \(70\.5, 20\) is outside the 64x64 image"):
        read_dataset(tiny_dataset)


def test_needle_csv_naming_a_frame_meta_lacks(tiny_dataset):
    (_first_seq(tiny_dataset) / "needle.csv").write_text("frame,tip_x,tip_y\n17,10,20\n")
    with pytest.raises(DatasetFormatError, match=r"needle\.csv: line 2: frame 17 is not in meta\.csv"):
        read_dataset(tiny_dataset)


def _force_free_dataset(root, kind="needle"):
    info = json.loads((root / "dataset.json").read_text())
    (root / "dataset.json").write_text(json.dumps({**info, "kind": kind}))
    return root


def test_force_free_kind_reads_without_forces_and_refuses_force_indexing(tiny_dataset):
    from usflow.data.datasets import ForcePairDataset, PairSpec

    root = _force_free_dataset(tiny_dataset)
    _rewrite_meta(root, ["frame", "time_s"], [[i, 0.1 * i] for i in range(6)])
    ds = read_dataset(root)
    seq = ds.split("train")[0]
    assert ds.info.kind == "needle" and not ds.info.has_forces and seq.force_n is None
    np.testing.assert_allclose(seq.time_s, 0.1 * np.arange(6))
    with pytest.raises(DatasetFormatError, match=r"seq_00/meta\.csv: has no force_n \(a force-free sequence kind\)"):
        ForcePairDataset(ds.split("train"), PairSpec())


def test_force_free_kind_needs_time(tiny_dataset):
    root = _force_free_dataset(tiny_dataset, "respiratory")
    _rewrite_meta(root, ["frame", "force_n"], [[i, 2.0] for i in range(6)])
    with pytest.raises(DatasetFormatError, match=r"seq_00/meta\.csv: missing column\(s\) time_s"):
        read_dataset(root)


def test_unknown_kind_is_refused(tiny_dataset):
    root = _force_free_dataset(tiny_dataset, "cardiac")
    with pytest.raises(DatasetFormatError, match=r"dataset\.json: 'kind' must be one of palpation, scanning, scanning_paired, respiratory, needle"):
        read_dataset(root)


def test_force_free_sequence_round_trip_with_needle_and_nan_flow(tmp_path):
    from usflow.data.format import DatasetInfo, write_dataset_info

    root = tmp_path / "needle_ds"
    write_dataset_info(root, DatasetInfo((32, 32), 0.2, kind="needle"))
    flow = np.zeros((32, 32, 2), np.float32)
    flow[5:9, 5:9] = np.nan  # ground truth undefined under the shaft
    tips = np.array([[3.0, 4.0], [np.nan, np.nan], [6.5, 7.0]])
    shafts = [np.array([[0.0, 0.0], [3.0, 4.0]]), np.zeros((0, 2)), np.array([[0.0, 0.0], [3.0, 3.5], [6.5, 7.0]])]
    write_sequence(root / "test" / "ins_0", [np.zeros((32, 32), np.uint8)] * 3, None, time_s=[0.0, 0.1, 0.2],
                   flows=[flow] * 3, needle_tips=tips, needle_shafts=shafts, attributes={"curvature": "small"})
    seq = read_dataset(root).split("test")[0]
    assert seq.attributes == {"curvature": "small"}
    np.testing.assert_array_equal(seq.needle_tips, tips)
    assert [s.shape for s in seq.needle_shafts] == [(2, 2), (0, 2), (3, 2)]
    np.testing.assert_array_equal(seq.needle_shafts[2], shafts[2])
    assert np.isnan(seq.load_flow(1)[6, 6]).all() and seq.force_n is None


def test_sequence_json_must_be_an_object(tiny_dataset):
    (_first_seq(tiny_dataset) / "sequence.json").write_text("[1, 2]")
    with pytest.raises(DatasetFormatError, match=r"seq_00/sequence\.json: expected a JSON object, got list"):
        read_dataset(tiny_dataset)


# ----------------------------------------------------------------------- region.png: the imaging-region mask


def test_region_round_trip(tmp_path):
    from usflow.data.format import DatasetInfo, write_dataset_info

    root = tmp_path / "with_region"
    write_dataset_info(root, DatasetInfo((32, 48), 0.2, kind="clip"))
    region = np.zeros((32, 48), bool)
    region[4:20, 8:40] = True
    write_sequence(root / "test" / "scan", [np.full((32, 48), 7, np.uint8)] * 2, None, time_s=[0.0, 0.1],
                   region=region)
    on_disk = np.asarray(Image.open(root / "test" / "scan" / "region.png"))
    assert on_disk.dtype == np.uint8 and set(np.unique(on_disk)) == {0, 255}
    seq = read_dataset(root).split("test")[0]
    assert seq.has_region and seq.load_region().dtype == bool
    np.testing.assert_array_equal(seq.load_region(), region)


def test_a_sequence_without_region(tiny_dataset):
    seq = read_dataset(tiny_dataset).split("train")[0]
    assert not seq.has_region
    with pytest.raises(DatasetFormatError, match=r"seq_00/region\.png: missing \(this sequence has no imaging-region mask\)"):
        seq.load_region()


def test_region_of_another_size_is_refused(tiny_dataset):
    Image.fromarray(np.zeros((32, 32), np.uint8)).save(_first_seq(tiny_dataset) / "region.png")
    with pytest.raises(DatasetFormatError, match=r"seq_00/region\.png: image is 32x32, dataset.json says 64x64"):
        read_dataset(tiny_dataset)


def test_region_with_other_values_or_colour_is_refused(tiny_dataset):
    path = _first_seq(tiny_dataset) / "region.png"
    Image.fromarray(np.full((64, 64), 1, np.uint8)).save(path)
    with pytest.raises(DatasetFormatError, match=r"region\.png: an imaging-region mask holds only 0 \(outside\) and "
                                                 r"255 \(inside\), found 1"):
        read_dataset(tiny_dataset)
    Image.fromarray(np.zeros((64, 64, 3), np.uint8)).save(path)
    with pytest.raises(DatasetFormatError, match=r"region\.png: expected 8-bit grayscale"):
        read_dataset(tiny_dataset)


def test_clip_kind_is_force_free(tiny_dataset):
    root = _force_free_dataset(tiny_dataset, "clip")
    _rewrite_meta(root, ["frame", "time_s"], [[i, 0.04 * i] for i in range(6)])
    ds = read_dataset(root)
    seq = ds.split("train")[0]
    assert ds.info.kind == "clip" and not ds.info.has_forces and seq.force_n is None
    with pytest.raises(DatasetFormatError, match=r"seq_00/meta\.csv: has no force_n"):
        seq.require_forces()
