"""Pairs by force, force-ordered windows, segmentation samples, and the datamodules over them."""

import numpy as np
import pytest
import torch

from usflow.data.datamodules import RegistrationDataModule, SegmentationDataModule
from usflow.data.datasets import ForcePairDataset, ForceSequenceDataset, PairSpec, SegmentationDataset, select_pairs
from usflow.data.format import read_dataset
from usflow.flow import flow_to_numpy, warp


def test_select_pairs_nearest_and_range(tiny_dataset):
    seq = read_dataset(tiny_dataset).split("train")[0]  # forces 2, 4, ..., 12
    assert select_pairs(seq, PairSpec(2.0, 10.4, tolerance_n=0.5)) == [(0, 4)]
    assert select_pairs(seq, PairSpec(2.0, 15.0, tolerance_n=1.0)) == []
    assert select_pairs(seq, PairSpec(2.0, (5.0, 9.0))) == [(0, 2), (0, 3)]


def test_a_reference_range_pairs_any_two_frames_once(tiny_dataset):
    seq = read_dataset(tiny_dataset).split("train")[0]  # forces 2, 4, ..., 12
    pairs = select_pairs(seq, PairSpec((2.0, 6.0), (2.0, 6.0)))
    assert pairs == [(0, 1), (0, 2), (1, 2)]  # the lighter frame as reference, never a frame with itself
    assert select_pairs(seq, PairSpec((5.0, 12.0), (9.0, 12.0))) == [(2, 4), (2, 5), (3, 4), (3, 5), (4, 5)]
    assert select_pairs(seq, PairSpec((9.0, 12.0), 2.0)) == []  # no frame lighter than 2 N
    item = ForcePairDataset([seq], PairSpec((2.0, 6.0), (2.0, 6.0)))[2]  # 4 N → 6 N: the ground truth between them
    inner = (slice(8, -8), slice(8, -8))
    assert float(item["force_reference"]) == 4.0 and float(item["force_deformed"]) == 6.0
    assert np.abs(flow_to_numpy(item["flow"]) - (seq.load_flow(2) - seq.load_flow(1)))[inner].max() < 0.2
    with pytest.raises(ValueError, match=r"reference_force_n: expected a force or \[low, high\] with low <= high"):
        PairSpec((6.0, 2.0), 10.0)


def test_pair_dataset_items_and_ground_truth(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    ds = ForcePairDataset(train, PairSpec(2.0, 10.0))
    assert len(ds) == len(train)
    item = ds[0]
    assert item["reference"].shape == (1, 64, 64) and item["flow"].shape == (2, 64, 64)
    assert float(item["force_deformed"]) == 10.0 and item["mask_deformed"].dtype == torch.int64
    # the ground truth registers the pair: deformed ≈ warp(reference, flow) far better than without it
    rec = warp(item["reference"][None], item["flow"][None])[0]
    assert (rec - item["deformed"]).abs().mean() < 0.3 * (item["reference"] - item["deformed"]).abs().mean()


def test_pair_ground_truth_between_two_deformed_frames(tiny_dataset):
    seq = read_dataset(tiny_dataset).split("train")[0]
    ds = ForcePairDataset([seq], PairSpec(6.0, 12.0))
    item = ds[0]
    # frames follow u_k = c_k · field, so the 6 N → 12 N flow is close to (u_12 − u_6) for a smooth field
    expected = seq.load_flow(5) - seq.load_flow(2)
    inner = (slice(8, -8), slice(8, -8))
    assert np.abs(flow_to_numpy(item["flow"]) - expected)[inner].max() < 0.2


def test_pair_dataset_names_forces_when_nothing_matches(tiny_dataset):
    with pytest.raises(ValueError, match=r"no pair matches reference 2.0 N / deformed 40.0 N"):
        ForcePairDataset(read_dataset(tiny_dataset).split("train"), PairSpec(2.0, 40.0))


def test_pair_spec_validates():
    with pytest.raises(ValueError, match="deformed_force_n"):
        PairSpec(2.0, (10.0, 5.0))


def test_force_sequence_windows_are_force_ordered(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    ds = ForceSequenceDataset(train, length=3, force_max_n=8.0)
    assert len(ds) == 2 * len(train)  # forces 2, 4, 6, 8 → two windows of three per sequence
    item = ds[1]
    assert item["images"].shape == (3, 1, 64, 64) and item["flows"].shape == (3, 2, 64, 64)
    assert torch.all(item["forces"][1:] > item["forces"][:-1])
    assert item["flows"][0].abs().max() < 1e-4  # flows are relative to the window's first frame
    with pytest.raises(ValueError, match="length"):
        ForceSequenceDataset(train, length=1)


def test_segmentation_dataset(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    ds = SegmentationDataset(train)
    assert len(ds) == 6 * len(train)
    assert ds[0]["mask"].shape == (64, 64) and ds[0]["mask"].max() == 1


def test_registration_datamodule_loaders(tiny_dataset):
    dm = RegistrationDataModule(str(tiny_dataset), batch_size=2, test_pair_sets={"a": {"deformed_force_n": 10.0}, "b": {"deformed_force_n": 12.0}})
    batch = next(iter(dm.train_dataloader()))
    assert batch["deformed"].shape[1:] == (1, 64, 64)
    loaders = dm.test_dataloader()
    assert dm.test_set_names == ["a", "b"] and len(loaders) == 2
    assert float(next(iter(loaders[1]))["force_deformed"][0]) == 12.0


def test_segmentation_datamodule(tiny_dataset):
    seg_dm = SegmentationDataModule(str(tiny_dataset), batch_size=3)
    assert next(iter(seg_dm.train_dataloader()))["mask"].shape == (3, 64, 64)


def test_missing_root_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="data.root=.*no such folder"):
        RegistrationDataModule(str(tmp_path / "nowhere")).setup()


def test_random_crop_is_shared_by_every_array(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    full = ForcePairDataset(train, PairSpec(2.0, 10.0))[0]
    torch.manual_seed(3)
    crop = ForcePairDataset(train, PairSpec(2.0, 10.0), crop_size=32)[0]
    assert crop["reference"].shape == (1, 32, 32) and crop["flow"].shape == (2, 32, 32) and crop["mask_deformed"].shape == (32, 32)
    # find the window in the full image: the same offset must match reference, flow and mask
    ref = full["reference"][0].unfold(0, 32, 1).unfold(1, 32, 1)
    top, left = map(int, torch.nonzero((ref == crop["reference"][0]).all(-1).all(-1))[0])
    assert torch.equal(full["flow"][:, top : top + 32, left : left + 32], crop["flow"])
    with pytest.raises(ValueError, match="crop_size"):
        ForcePairDataset(train, PairSpec(2.0, 10.0), crop_size=100)


def test_sift_maps_are_binary_and_computed_once_per_frame(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    ds = ForcePairDataset(train, PairSpec(2.0, (4.0, 12.0)), feature_radius=4)
    first, second = ds[0], ds[1]  # two pairs of one sequence share their reference frame
    assert first["features_reference"].shape == (1, 64, 64)
    assert set(first["features_deformed"].unique().tolist()) <= {0.0, 1.0}
    assert torch.equal(first["features_reference"], second["features_reference"])
    assert len(ds._feature_maps) == 3  # the reference and two deformed frames
