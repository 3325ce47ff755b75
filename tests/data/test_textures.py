"""Generated textures and their known-motion pairs: pre-training images that are not the phantom's."""

import numpy as np
import pytest
import torch
from scipy.ndimage import uniform_filter

from usflow.data.datamodules import TextureMotionDataModule
from usflow.data.known_motion import KnownMotion
from usflow.data.textures import TextureMotionDataset, photometric_jitter, random_ultrasound_texture
from usflow.flow import warp


def test_textures_are_reproducible_speckle_in_the_unit_range():
    a, b = (random_ultrasound_texture(64, np.random.default_rng(5)) for _ in range(2))
    other = random_ultrasound_texture(64, np.random.default_rng(6))
    assert a.shape == (64, 64) and a.dtype == np.float32 and 0.0 <= a.min() and a.max() <= 1.0
    assert np.array_equal(a, b) and not np.array_equal(a, other)
    # speckle: neighbouring pixels correlate (the PSF), pixels 10 px apart barely do
    centred = a - a.mean()
    near = (centred[:, :-1] * centred[:, 1:]).mean() / centred.var()
    far = (centred[:, :-10] * centred[:, 10:]).mean() / centred.var()
    assert near > 0.3 and near > far + 0.2


def test_too_small_textures_are_refused():
    with pytest.raises(ValueError, match="size"):
        random_ultrasound_texture(8, np.random.default_rng(0))


def test_jitter_changes_exposure_within_the_unit_range_and_zero_leaves_the_image():
    image = random_ultrasound_texture(32, np.random.default_rng(0))
    assert photometric_jitter(image, np.random.default_rng(1), 0.0) is image
    jittered = photometric_jitter(image, np.random.default_rng(1), 0.3)
    assert 0.0 <= jittered.min() and jittered.max() <= 1.0 and not np.allclose(jittered, image)


@pytest.mark.parametrize("p_zero, p_shift", [(1.0, 0.0), (0.0, 1.0), (0.0, 0.0)])
def test_each_pair_is_made_by_its_flow(p_zero, p_shift):
    exact = KnownMotion(p_zero=p_zero, p_shift=p_shift, noise=0.0, warps={"decorrelation": 0.0, "translation_px": 3.0})
    data = TextureMotionDataset(length=4, size=48, margin=8, motion=exact, jitter=0.0, seed=2)
    item = data[1]
    reference, deformed = item["reference"][0].numpy(), item["deformed"][0].numpy()
    flow = item["flow"].permute(1, 2, 0).numpy()
    assert reference.shape == (48, 48) and item["valid"].shape == (48, 48)
    if p_zero == 1.0:
        assert not flow.any() and np.array_equal(reference, deformed)
    inner = item["valid"].numpy().copy()
    inner[:2], inner[-2:], inner[:, :2], inner[:, -2:] = False, False, False, False
    np.testing.assert_allclose(warp(reference, flow)[inner], deformed[inner], atol=1e-5)
    assert np.array_equal(data[1]["deformed"], item["deformed"])  # reproducible from (seed, index)


def test_texture_pairs_refuse_force_pair_options():
    with pytest.raises(ValueError, match="teacher"):
        TextureMotionDataModule(train_crop=64, teacher=object())
    with pytest.raises(ValueError, match="known_motion"):
        TextureMotionDataModule(train_crop=64, known_motion={})
    with pytest.raises(ValueError, match="train_crop"):
        TextureMotionDataModule()


def test_fine_tuning_can_rehearse_texture_pairs_in_place_of_crop_pairs(tiny_dataset):
    from usflow.data.datamodules import RegistrationDataModule
    from usflow.data.known_motion import KEYS

    dm = RegistrationDataModule(str(tiny_dataset), train_crop=32, known_motion={}, known_motion_images="textures")
    dm.setup()
    data = dm.split_dataset("train")
    torch.manual_seed(0)
    item = data[0]
    assert set(KEYS) <= set(item) and item["known_reference"].shape == item["reference"].shape
    assert not torch.equal(item["known_reference"], item["reference"])  # a texture, not the crop
    torch.manual_seed(0)
    assert torch.equal(data[0]["known_deformed"], item["known_deformed"])  # drawn from torch's generator
    with pytest.raises(ValueError, match="known_motion"):
        RegistrationDataModule(str(tiny_dataset), train_crop=32, known_motion={"p_zero": 0.5}, known_motion_images="textures")
    with pytest.raises(ValueError, match="known_motion_images"):
        RegistrationDataModule(str(tiny_dataset), train_crop=32, known_motion={}, known_motion_images="phantom")


def test_fluid_regions_are_large_and_dark_and_off_by_default():
    plain = random_ultrasound_texture(96, np.random.default_rng(3))
    assert np.array_equal(random_ultrasound_texture(96, np.random.default_rng(3), fluid_probability=0.0), plain)
    # the darkest 21 × 21 window: speckle with shadows keeps some echo, a fluid region holds almost none
    darkest = lambda image: float(uniform_filter(image, 21).min())  # noqa: E731
    fluid = [darkest(random_ultrasound_texture(96, np.random.default_rng(s), fluid_probability=1.0)) for s in range(6)]
    tissue = [darkest(random_ultrasound_texture(96, np.random.default_rng(s))) for s in range(6)]
    assert np.median(fluid) < 0.01 and np.median(tissue) > 0.02
    with pytest.raises(ValueError, match="fluid_probability"):
        TextureMotionDataset(fluid_probability=1.5)
