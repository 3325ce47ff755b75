"""Crops of real scanner images for known-motion pairs: drawn inside the imaging region; reserved files refused."""

import numpy as np
import pytest
import torch

from usflow.data.image_crops import ImageCrops, resolve_image_file
from usflow.data.known_motion import KnownMotion, KnownMotionDataset

PHILIPS = "pydicom-data:JPGLosslessP14SV1_1s_1f_8b.dcm"  # a sector scan, black around it; not a real-frames source


@pytest.mark.parametrize("spec", ["pydicom-data:US1_UNCR.dcm", "pydicom-data:US1_J2KI.dcm", "/x/gdcm-US-ALOKA-16_big.dcm",
                                  "pydicom-data:color3d_jpeg_baseline.dcm", "somewhere/examples_ybr_color.dcm"])
def test_the_sources_of_the_evaluation_frames_are_refused(spec):
    with pytest.raises(ValueError, match="kept for evaluation"):
        resolve_image_file(spec)


def test_a_missing_file_is_a_one_line_error(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        resolve_image_file(str(tmp_path / "scan.dcm"))
    with pytest.raises(ValueError, match="no such file in the installed pydicom-data"):
        resolve_image_file("pydicom-data:not_a_file.dcm")


def test_crops_are_centred_in_the_imaging_region_and_reproducible():
    crops = ImageCrops([PHILIPS], 96)
    first = [crops.draw(np.random.default_rng(s)) for s in range(12)]
    again = [crops.draw(np.random.default_rng(s)) for s in range(12)]
    assert all(c.shape == (96, 96) and c.dtype == np.float32 and 0 <= c.min() and c.max() <= 1 for c in first)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    # centred in the B-mode sector (an echocardiogram: its chambers are dark too), not in the black around it
    frame_mean = crops.frames[0].mean()
    assert np.median([c[40:56, 40:56].mean() for c in first]) > 2 * frame_mean
    assert len({c.tobytes() for c in first}) == 12
    with pytest.raises(ValueError, match="smaller than the 4096 px"):
        ImageCrops([PHILIPS], 4096)


class _Constant:
    def draw(self, rng):
        return np.full((32, 32), 0.7, np.float32)


def test_known_motion_pairs_come_from_the_images_at_their_share():
    items = [{"reference": torch.zeros(1, 32, 32), "deformed": torch.zeros(1, 32, 32)}] * 40
    motion = KnownMotion(p_zero=1.0, p_shift=0.0, noise=0.0)
    torch.manual_seed(0)
    always = KnownMotionDataset(items, motion, images=_Constant(), image_probability=1.0)
    assert all(torch.allclose(always[i]["known_reference"], torch.full((1, 32, 32), 0.7)) for i in range(5))
    half = KnownMotionDataset(items, motion, images=_Constant(), image_probability=0.5)
    from_images = sum(bool(half[i]["known_reference"].mean() > 0.5) for i in range(40))
    assert 10 <= from_images <= 30  # the others are the item's own (black) crop
    with pytest.raises(ValueError, match="image_probability"):
        KnownMotionDataset(items, motion, image_probability=0.5)  # no images to draw from


def test_the_datamodule_takes_known_motion_files_only_with_known_motion_pairs(tiny_dataset):
    from usflow.data.datamodules import RegistrationDataModule

    with pytest.raises(ValueError, match="known_motion_files"):
        RegistrationDataModule(str(tiny_dataset), train_crop=48, known_motion_files=[PHILIPS])  # no known_motion
    dm = RegistrationDataModule(str(tiny_dataset), batch_size=2, train_crop=48, known_motion={},
                                known_motion_files=[PHILIPS], known_motion_file_probability=1.0)
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    assert batch["known_reference"].shape == (2, 1, 48, 48)
    assert not torch.equal(batch["known_reference"][0], batch["known_reference"][1])
