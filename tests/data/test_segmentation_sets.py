"""The training sets of Table 5.1 (sizes, forces, masks aligned with images) and the datamodule that serves them."""

import numpy as np
import pytest
import torch

from usflow.baselines.opencv import DISRegistrar
from usflow.data.datamodules import SegmentationDataModule
from usflow.data.datasets import SegmentationDataset
from usflow.data.format import read_dataset
from usflow.data.segmentation_sets import TRAINING_SETS, ElasticAugmented, training_set
from usflow.data.synthetic_export import export_synthetic
from usflow.synthesis import ConstantStiffness

SYNTHETIC_FORCES = [4.0, 14.0, 20.0]
ELASTIC = {"spacing": [16, 16], "magnitude_range": [3.0, 3.0], "prob": 1.0}


@pytest.fixture(scope="module")
def paired(tmp_path_factory):
    """A tiny force dataset (frames at 2–12 N; 2 train sequences) and a K_const export of its train split."""
    from ..conftest import write_tiny_dataset

    root = write_tiny_dataset(tmp_path_factory.mktemp("data") / "tiny")
    kconst = export_synthetic(tmp_path_factory.mktemp("syn") / "kconst", root, ConstantStiffness(), DISRegistrar(),
                              forces=SYNTHETIC_FORCES, progress=False)
    return root, kconst


def _forces(dataset) -> list[float]:
    return sorted(float(dataset[i]["force"]) for i in range(len(dataset)))


def test_the_real_sets_hold_the_frames_at_their_forces(paired):
    root, _ = paired
    real = read_dataset(root).split("train")
    assert _forces(training_set("d2", real, {})) == [2.0, 2.0]
    assert _forces(training_set("d10", real, {})) == [10.0, 10.0]
    assert _forces(training_set("d2_d10", real, {})) == [2.0, 2.0, 10.0, 10.0]


def test_the_synthetic_sets_add_every_exported_force_of_every_training_pair(paired):
    root, kconst = paired
    real, synthetic = read_dataset(root).split("train"), read_dataset(kconst).split("train")
    dataset = training_set("d2_d10_kconst", real, {"kconst": synthetic}, image_size=32)
    assert len(dataset) == 4 + 2 * len(SYNTHETIC_FORCES)
    assert _forces(dataset) == sorted([2.0, 2.0, 10.0, 10.0] + SYNTHETIC_FORCES * 2)
    item = dataset[len(dataset) - 1]
    assert item["image"].shape == (1, 32, 32) and item["mask"].shape == (32, 32)


def test_synthetic_masks_are_the_reference_masks_moved_with_the_images(paired):
    """K_const warps image and mask by one flow: where the tiny data's disk (its only vessel) moves, both move."""
    root, kconst = paired
    synthetic = read_dataset(kconst).split("train")[0]
    real = read_dataset(root).split("train")[0]
    reference_mask = real.load_mask(0)
    for i in range(len(synthetic)):
        mask, image = synthetic.load_mask(i), synthetic.load_image(i)
        assert mask.shape == image.shape and set(np.unique(mask)) <= {0, 1}
        assert abs(int(mask.sum()) - int(reference_mask.sum())) < 0.3 * reference_mask.sum()


def test_a_set_that_needs_a_synthetic_dataset_says_which(paired):
    real = read_dataset(paired[0]).split("train")
    with pytest.raises(ValueError, match="needs the kvar synthetic set"):
        training_set("d2_d10_kvar", real, {})
    with pytest.raises(ValueError, match="train_set: expected one of d2, d10"):
        training_set("d4", real, {})
    with pytest.raises(ValueError, match=r"forces=\[16.0\]: none of"):
        SegmentationDataset(real, forces=[16.0])


class _LabelImages(torch.utils.data.Dataset):
    """One sample whose image is its mask (labels 0, 1, 2 as intensities 0, 0.5, 1): any misalignment shows."""

    def __len__(self):
        return 1

    def __getitem__(self, index):
        mask = torch.zeros(64, 64, dtype=torch.long)
        mask[20:40, 20:40], mask[45:55, 10:22] = 1, 2
        return {"image": mask[None].float() / 2, "mask": mask, "force": torch.tensor(2.0), "sequence": "toy"}


def test_elastic_augmentation_moves_image_and_mask_together():
    dataset, plain = ElasticAugmented(_LabelImages(), **ELASTIC), _LabelImages()[0]
    torch.manual_seed(0)
    moved = dataset[0]
    assert moved["mask"].dtype == torch.int64 and type(moved["mask"]) is torch.Tensor
    assert (moved["mask"] != plain["mask"]).sum() > 50  # the field moved the squares
    agree = ((moved["image"][0] * 2).round().long() == moved["mask"]).float().mean()
    assert agree > 0.98  # the image moved with the mask (only interpolated edge pixels differ)
    torch.manual_seed(0)
    assert torch.equal(dataset[0]["mask"], moved["mask"])  # reproducible from torch's seed
    torch.manual_seed(1)
    assert not torch.equal(dataset[0]["mask"], moved["mask"])  # a new field per draw


def test_the_elastic_set_deforms_the_real_images(paired):
    real = read_dataset(paired[0]).split("train")
    dataset = training_set("d2_d10_elastic", real, {}, elastic=ELASTIC)
    assert isinstance(dataset, ElasticAugmented) and len(dataset) == 4
    assert not torch.equal(dataset[0]["image"], dataset.dataset[0]["image"])


def test_the_datamodule_trains_on_the_set_and_validates_at_the_real_forces(paired):
    root, kconst = paired
    dm = SegmentationDataModule(str(root), train_set="d2_d10_kconst", synthetic={"kconst": str(kconst), "kvar": None},
                                val_forces=[2.0, 10.0], image_size=32, batch_size=2)
    dm.setup()
    assert len(dm.split_dataset("train")) == 4 + 2 * len(SYNTHETIC_FORCES)
    assert _forces(dm.split_dataset("val")) == [2.0, 10.0]
    assert len(dm.split_dataset("test")) == 6  # every force of the test sequence


def test_the_datamodule_refuses_a_missing_synthetic_folder_in_one_line(paired, tmp_path):
    dm = SegmentationDataModule(str(paired[0]), train_set="d2_d10_kvar", synthetic={"kvar": str(tmp_path / "none")})
    with pytest.raises(FileNotFoundError, match="data.synthetic.kvar=.*no such folder.*generate.py dataset=synthetic_kvar"):
        dm.setup()
    with pytest.raises(FileNotFoundError, match="data.synthetic.kconst=None: no such folder"):
        SegmentationDataModule(str(paired[0]), train_set="d2_d10_kconst", synthetic={"kvar": str(paired[1])}).setup()
    with pytest.raises(ValueError, match="train_set: expected one of"):
        SegmentationDataModule(str(paired[0]), train_set="everything")


def test_every_synthetic_set_has_a_generate_command_and_a_folder_in_the_config():
    from pathlib import Path

    from omegaconf import OmegaConf

    from usflow.data.segmentation_sets import SYNTHETIC_SETS

    config = OmegaConf.load(Path(__file__).resolve().parents[2] / "configs" / "data" / "paired_segmentation.yaml")
    used = {spec.synthetic for spec in TRAINING_SETS.values() if spec.synthetic is not None}
    assert used == set(SYNTHETIC_SETS) == set(config.synthetic) and config.train_set in TRAINING_SETS
