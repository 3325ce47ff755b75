"""Synthesis data: registered force windows, whole locations with their 2 N / 10 N pair, and the synthetic export
read back by the dataset loader."""

import logging

import pytest
import torch

from usflow.baselines import DISRegistrar, IdentityRegistrar
from usflow.data.datamodules import SegmentationDataModule, SynthesisDataModule
from usflow.data.datasets import ForceSequenceDataset
from usflow.data.format import read_dataset
from usflow.data.synthesis import RegisteredWindows, SynthesisLocations, registered_flows
from usflow.data.synthetic_export import export_synthetic
from usflow.flow import warp
from usflow.synthesis import ConstantStiffness


def test_windows_carry_the_registrar_s_flows_from_their_first_frame_at_the_synthesis_size(tiny_dataset):
    windows = ForceSequenceDataset(read_dataset(tiny_dataset).split("train"), length=5, force_max_n=10.5)
    full = RegisteredWindows(windows, DISRegistrar(), image_size=64, progress=False)
    half = RegisteredWindows(windows, DISRegistrar(), image_size=32, progress=False)
    item, small = full[0], half[0]
    assert item["images"].shape == (5, 1, 64, 64) and item["flows"].shape == (5, 2, 64, 64)
    assert small["images"].shape == (5, 1, 32, 32) and small["masks"].shape == (5, 32, 32)
    assert torch.equal(item["flows"][0], torch.zeros(2, 64, 64)) and item["forces"].tolist() == [2, 4, 6, 8, 10]
    # the flow registers frame t onto frame 0, and halves with the grid
    reconstructed = warp(item["images"][:1], item["flows"][4:5])
    assert (reconstructed - item["images"][4:5]).abs().mean() < (item["images"][0] - item["images"][4]).abs().mean()
    ratio = small["flows"][4].abs().mean() / item["flows"][4].abs().mean()
    assert float(ratio) == pytest.approx(0.5, rel=0.1)


def test_registered_flows_of_frame_zero_are_zero_by_definition():
    images = torch.rand(3, 1, 32, 32)
    flows = registered_flows(IdentityRegistrar(), images)
    assert flows.shape == (3, 2, 32, 32) and not flows.any()


def test_locations_pick_the_frames_nearest_the_pair_s_forces(tiny_dataset, caplog):
    sequences = read_dataset(tiny_dataset).split("val")
    item = SynthesisLocations(sequences, DISRegistrar(), image_size=64, progress=False)[0]
    assert float(item["forces"][item["reference_index"]]) == 2.0 and float(item["forces"][item["deformed_index"]]) == 10.0
    assert item["flow"].shape == item["gt_flow"].shape == (2, 64, 64) and item["masks"].shape == (6, 64, 64)
    with caplog.at_level(logging.WARNING), pytest.raises(ValueError, match="no location"):
        SynthesisLocations(sequences, DISRegistrar(), deformed_force_n=30.0, progress=False)
    assert "location left out" in caplog.text


def test_the_datamodule_validates_its_settings_and_serves_one_location_per_batch(tiny_dataset):
    with pytest.raises(ValueError, match="registrar"):
        SynthesisDataModule(str(tiny_dataset), registrar="dis")
    with pytest.raises(ValueError, match="multiple of 4"):
        SynthesisDataModule(str(tiny_dataset), registrar=DISRegistrar(), image_size=30)
    dm = SynthesisDataModule(str(tiny_dataset), registrar=DISRegistrar(), image_size=32, batch_size=2,
                             train_window={"length": 5, "force_max_n": 10.5})
    batch = next(iter(dm.train_dataloader()))
    assert batch["images"].shape == (2, 5, 1, 32, 32) and batch["flows"].shape == (2, 5, 2, 32, 32)
    location = next(iter(dm.val_dataloader()))
    assert location["images"].shape == (6, 1, 32, 32) and isinstance(location["sequence"], str)


def test_the_export_is_a_dataset_the_loaders_read(tiny_dataset, tmp_path):
    out = export_synthetic(tmp_path / "kconst", tiny_dataset, ConstantStiffness(), DISRegistrar(),
                           splits=("train", "val"), forces=(4.0, 6.0, 12.0), progress=False)
    dataset = read_dataset(out)
    assert dataset.info.kind == "palpation" and dataset.info.generator["method"] == "kconst"
    assert [len(dataset.split(s)) for s in ("train", "val")] == [2, 1]
    sequence = dataset.split("train")[0]
    assert sequence.force_n.tolist() == [4.0, 6.0, 12.0] and sequence.has_masks and not sequence.has_flow
    assert sequence.attributes["force_deformed_n"] == 10.0
    samples = SegmentationDataModule(str(out), batch_size=3)
    assert next(iter(samples.train_dataloader()))["mask"].shape == (3, 64, 64)
    with pytest.raises(FileExistsError, match="not empty"):
        export_synthetic(out, tiny_dataset, ConstantStiffness(), DISRegistrar(), progress=False)
