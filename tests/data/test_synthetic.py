"""Synthetic-warp pairs: the flow is exact by construction, smooth and non-folding; items reproducible."""

import numpy as np
import pytest
import torch

from usflow.data.datamodules import SyntheticWarpDataModule
from usflow.data.format import read_dataset
from usflow.data.synthetic import SyntheticWarpDataset, WarpDistribution, random_smooth_flow
from usflow.flow import jacobian_determinant, warp


def test_random_flows_do_not_fold_and_span_small_to_large():
    rng = np.random.default_rng(0)
    flows = [random_smooth_flow(96, 128, rng) for _ in range(40)]
    assert all(f.shape == (96, 128, 2) and f.dtype == np.float32 for f in flows)
    assert min(float(jacobian_determinant(f).min()) for f in flows) > 0.2
    means = [float(np.linalg.norm(f, axis=-1).mean()) for f in flows]
    assert min(means) < 6.0 and max(means) > 12.0
    none = WarpDistribution(scale_x=0, scale_y=0, rotation_deg=0, translation_px=0, field_px=0, n_bumps=0)
    assert not random_smooth_flow(32, 32, rng, none).any()


def test_items_are_exact_warps_cropped_together_and_reproducible(tiny_dataset):
    sequences = read_dataset(tiny_dataset).split("train")
    clean = WarpDistribution(noise=0.0, decorrelation=0.0)
    data = SyntheticWarpDataset(sequences, length=6, crop_size=48, distribution=clean, seed=3)
    item = data[2]
    assert item["reference"].shape == (1, 48, 48) and item["flow"].shape == (2, 48, 48)
    assert item["valid"].dtype == torch.bool and len(data) == 6
    torch.testing.assert_close(data[2]["flow"], item["flow"])  # same index, same pair
    assert not torch.equal(data[3]["flow"], item["flow"])
    whole = SyntheticWarpDataset(sequences, length=6, distribution=clean, seed=3)[2]
    rebuilt = warp(whole["reference"][None], whole["flow"][None])[0]
    inside = whole["valid"]
    assert float((rebuilt - whole["deformed"])[0][inside].abs().max()) < 1e-5


def test_photometric_noise_and_bad_arguments(tiny_dataset):
    sequences = read_dataset(tiny_dataset).split("train")
    for changes in ({"noise": 0.05, "decorrelation": 0.0}, {"noise": 0.0, "decorrelation": 0.5}):
        noisy = SyntheticWarpDataset(sequences, length=2, distribution=WarpDistribution(**changes))[0]
        rebuilt = warp(noisy["reference"][None], noisy["flow"][None])[0]
        assert float((rebuilt - noisy["deformed"]).abs().mean()) > 0.005, changes
    with pytest.raises(ValueError, match="crop_size"):
        SyntheticWarpDataset(sequences, crop_size=1000)
    with pytest.raises(ValueError, match="length"):
        SyntheticWarpDataset(sequences, length=0)
    with pytest.raises(ValueError, match="scale_y"):
        WarpDistribution(scale_y=-0.1)
    with pytest.raises(ValueError, match="grid"):
        WarpDistribution(grid=1)


def test_datamodule_trains_on_warps_and_validates_on_force_pairs(tiny_dataset):
    dm = SyntheticWarpDataModule(str(tiny_dataset), train_length=5, train_crop=32, batch_size=2, warps={"translation_px": 3.0})
    train = next(iter(dm.train_dataloader()))
    assert set(train) == {"reference", "deformed", "flow", "valid"} and train["flow"].shape == (2, 2, 32, 32)
    val = next(iter(dm.val_dataloader()))
    assert "force_deformed" in val and val["reference"].shape[-1] == 64
    assert dm.distribution.translation_px == 3.0
