"""Known-motion pairs: zero, shifts and smooth warps of a training image, with the flow that made them."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.data.datasets import ForcePairDataset, PairSpec
from usflow.data.format import read_dataset
from usflow.data.known_motion import KEYS, KnownMotion, KnownMotionDataset, known_motion_pair
from usflow.flow import warp


def _image(size=64, seed=0):
    rng = np.random.default_rng(seed)
    img = gaussian_filter(rng.random((size, size)), 1.2)
    return ((img - img.min()) / np.ptp(img)).astype(np.float32)


def test_each_kind_of_motion_is_drawn_and_its_flow_made_the_pair():
    image = _image()
    only = lambda **p: KnownMotion(noise=0.0, warps={"decorrelation": 0.0}, **p)  # noqa: E731
    zero = known_motion_pair(image, np.random.default_rng(0), only(p_zero=1.0, p_shift=0.0))
    assert not zero["flow"].any() and np.array_equal(zero["deformed"], zero["reference"])
    shift = known_motion_pair(image, np.random.default_rng(1), only(p_zero=0.0, p_shift=1.0, shift_px=3.0))
    v = shift["flow"][0, 0]
    assert np.allclose(shift["flow"], v) and 0 < np.abs(v).max() <= 3.0
    np.testing.assert_allclose(shift["deformed"], warp(image, shift["flow"]), atol=1e-6)
    smooth = known_motion_pair(image, np.random.default_rng(2), only(p_zero=0.0, p_shift=0.0))
    assert smooth["flow"].std(axis=(0, 1)).max() > 0.05  # not a constant: a deformation
    assert smooth["valid"].dtype == bool and smooth["valid"].mean() > 0.5
    assert KnownMotion(warps={"decorrelation": 0.0}).warps.translation_px == 6.0  # a dict changes the small warps only


def test_noise_is_independent_between_the_two_images():
    pair = known_motion_pair(_image(), np.random.default_rng(3), KnownMotion(p_zero=1.0, p_shift=0.0, noise=0.02))
    difference = pair["deformed"] - pair["reference"]
    assert not pair["flow"].any() and 0 < difference.std() < 0.05


def test_the_mixture_of_motions_follows_its_probabilities():
    image = _image(32)
    kinds = []
    for seed in range(200):
        flow = known_motion_pair(image, np.random.default_rng(seed), KnownMotion(p_zero=0.3, p_shift=0.3))["flow"]
        kinds.append("zero" if not flow.any() else "shift" if np.allclose(flow, flow[0, 0]) else "warp")
    share = {k: kinds.count(k) / len(kinds) for k in ("zero", "shift", "warp")}
    assert abs(share["zero"] - 0.3) < 0.1 and abs(share["shift"] - 0.3) < 0.1 and abs(share["warp"] - 0.4) < 0.1


def test_a_magnified_image_is_moved_in_its_own_pixels():
    ramp = np.tile(np.linspace(0.0, 1.0, 64, dtype=np.float32), (64, 1))  # grey rises by 1/63 per px along x
    only = lambda **p: KnownMotion(noise=0.0, warps={"decorrelation": 0.0}, **p)  # noqa: E731
    slopes = []
    for seed in range(20):
        pair = known_motion_pair(ramp, np.random.default_rng(seed), only(p_zero=0.0, p_shift=1.0, zoom_max=2.0))
        reference = pair["reference"]
        slopes.append(np.diff(reference[:, 8:-8], axis=1).mean() * 63)  # 1 / the magnification
        np.testing.assert_allclose(pair["deformed"], warp(reference, pair["flow"]), atol=1e-5)  # moved after magnifying
    assert 0.5 <= min(slopes) and max(slopes) < 1.0 and np.ptp(slopes) > 0.2  # magnified 1-2 times, each pair its own
    plain = known_motion_pair(ramp, np.random.default_rng(0), only(p_zero=0.0, p_shift=1.0))
    assert np.array_equal(plain["reference"], ramp)  # zoom_max 1 (the default) magnifies nothing


def test_dataset_adds_a_pair_from_each_items_reference(tiny_dataset):
    pairs = ForcePairDataset(read_dataset(tiny_dataset).split("train"), PairSpec(2.0, (3.0, 22.0), 1.0), crop_size=48)
    torch.manual_seed(0)
    item = KnownMotionDataset(pairs, KnownMotion(p_zero=1.0, p_shift=0.0, noise=0.0))[0]
    assert set(KEYS) <= set(item) and "flow" in item  # the phantom's own ground truth stays as it was
    assert item["known_reference"].shape == (1, 48, 48) and item["known_flow"].shape == (2, 48, 48)
    torch.testing.assert_close(item["known_reference"], item["reference"])  # made from the item's own image
    torch.manual_seed(0)
    again = KnownMotionDataset(pairs, KnownMotion())[0]
    torch.manual_seed(0)
    assert torch.equal(again["known_deformed"], KnownMotionDataset(pairs, KnownMotion())[0]["known_deformed"])


@pytest.mark.parametrize("kwargs, message", [
    ({"p_zero": 0.8, "p_shift": 0.5}, "summing to <= 1"), ({"p_zero": -0.1}, "summing to <= 1"),
    ({"noise": -1.0}, "shift_px, noise"), ({"warps": {"grid": 1}}, "grid"), ({"zoom_max": 0.5}, "zoom_max"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        KnownMotion(**kwargs)


def test_datamodule_adds_known_motion_to_training_batches_only(tiny_dataset):
    from usflow.data.datamodules import RegistrationDataModule

    dm = RegistrationDataModule(str(tiny_dataset), batch_size=2, train_crop=48, known_motion={"p_zero": 0.5})
    dm.setup()
    train = next(iter(dm.train_dataloader()))
    assert train["known_flow"].shape == (2, 2, 48, 48) and train["known_valid"].dtype == torch.bool
    assert not set(KEYS) & set(next(iter(dm.val_dataloader())))
    assert dm.known_motion.p_zero == 0.5
    assert not set(KEYS) & set(next(iter(RegistrationDataModule(str(tiny_dataset), batch_size=2, train_crop=48).train_dataloader())))


def test_a_fluid_region_darkens_a_large_part_of_the_image_and_moves_with_it():
    image = _image(size=96, seed=4) * 0.5 + 0.5  # tissue: no pixel darker than 0.5
    with_fluid = KnownMotion(p_zero=0.0, p_shift=1.0, shift_px=3.0, noise=0.0, warps={"decorrelation": 0.0}, p_fluid=1.0)
    pair = known_motion_pair(image, np.random.default_rng(5), with_fluid)
    dark = pair["reference"] < 0.25
    assert 0.02 < dark.mean() < 0.9  # a region, not the whole image: semi-axes of 15-50 % of the sides
    np.testing.assert_allclose(pair["deformed"], warp(pair["reference"], pair["flow"]), atol=1e-5)  # it moved with the image
    without = known_motion_pair(image, np.random.default_rng(5), replace(with_fluid, p_fluid=0.0))
    assert (without["reference"] >= 0.5).all()  # p_fluid=0: no dark region
    with pytest.raises(ValueError, match=r"p_fluid: expected a probability in \[0, 1\], got 1.5"):
        KnownMotion(p_fluid=1.5)
