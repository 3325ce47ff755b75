"""SegmentationDataset / SegmentationDataModule resampled to ``image_size``: images by area, masks nearest."""

import pytest
import torch

from usflow.data.datamodules import SegmentationDataModule
from usflow.data.datasets import SegmentationDataset
from usflow.data.format import read_dataset


def test_image_size_resamples_images_by_area_and_masks_nearest(tiny_dataset):
    train = read_dataset(tiny_dataset).split("train")
    stored, resized = SegmentationDataset(train)[3], SegmentationDataset(train, image_size=32)[3]
    assert resized["image"].shape == (1, 32, 32) and resized["mask"].shape == (32, 32)
    torch.testing.assert_close(resized["image"], torch.nn.functional.avg_pool2d(stored["image"], 2))
    assert resized["mask"].dtype == torch.int64 and set(resized["mask"].unique().tolist()) == {0, 1}
    assert abs(resized["mask"].float().mean() - stored["mask"].float().mean()) < 0.02
    assert resized["force"] == stored["force"]


def test_the_datamodule_resamples_every_split(tiny_dataset):
    dm = SegmentationDataModule(str(tiny_dataset), batch_size=2, image_size=48)
    for loader in (dm.train_dataloader(), dm.val_dataloader(), dm.test_dataloader()):
        batch = next(iter(loader))
        assert batch["image"].shape == (2, 1, 48, 48) and batch["mask"].shape == (2, 48, 48)


def test_an_invalid_image_size_is_a_one_line_error(tiny_dataset):
    with pytest.raises(ValueError, match="image_size: expected a height in px"):
        SegmentationDataset(read_dataset(tiny_dataset).split("train"), image_size=0)
