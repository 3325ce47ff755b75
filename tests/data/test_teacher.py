"""Teacher flows for distillation: the forward-backward mask, the labels of whole pairs, their crops."""

import numpy as np
import pytest
import torch

from tests.conftest import smooth_field
from usflow.baselines import DISRegistrar
from usflow.baselines.base import Registrar
from usflow.data.datamodules import RegistrationDataModule, SyntheticWarpDataModule
from usflow.data.teacher import consistent_pixels, teacher_labels
from usflow.flow import flow_to_torch, relative_flow


def test_a_flow_and_its_inverse_are_consistent_and_a_flow_and_itself_are_not():
    forward = smooth_field(64, np.random.default_rng(0), amplitude=3.0)
    inverse = relative_flow(forward, np.zeros_like(forward))  # v with v(x + u(x)) = -u(x)
    u, v = flow_to_torch(forward)[None], flow_to_torch(inverse)[None]
    inside = (torch.arange(64)[None, :] + u[0, 0] >= -0.5) & (torch.arange(64)[:, None] + u[0, 1] >= -0.5)
    inside &= (torch.arange(64)[None, :] + u[0, 0] <= 63.5) & (torch.arange(64)[:, None] + u[0, 1] <= 63.5)
    assert consistent_pixels(u, v)[0][inside].float().mean() > 0.95  # (the inverse is iterative near the border)
    assert not consistent_pixels(u, v)[0][~inside].any()  # nothing to match outside the reference
    shift = torch.zeros(1, 2, 64, 64)
    shift[:, 0] = 2.0
    assert not consistent_pixels(shift, shift).any()  # 2 px there and 2 px back: a 4 px round trip
    assert consistent_pixels(torch.zeros(1, 2, 64, 64), torch.zeros(1, 2, 64, 64)).all()


class _ImageAsFlow(Registrar):
    """A stand-in teacher whose flow is a known function of the deformed image: 3·I_d in both components."""

    def forward(self, deformed, reference):
        return torch.cat([3.0 * deformed, 3.0 * deformed], dim=1)


def test_labels_are_the_teachers_flows_of_whole_pairs_cropped_with_the_item(tiny_dataset):
    dm = RegistrationDataModule(str(tiny_dataset), batch_size=2, train_crop=40, teacher=_ImageAsFlow())
    dm.setup()
    item = dm.split_dataset("train")[0]
    assert item["teacher_flow"].shape == (2, 40, 40) and item["teacher_valid"].dtype == torch.bool
    torch.testing.assert_close(item["teacher_flow"][0], 3.0 * item["deformed"][0])  # the same window as the images
    assert "teacher_flow" not in next(iter(dm.val_dataloader()))
    plain = RegistrationDataModule(str(tiny_dataset), batch_size=2, train_crop=40)
    plain.setup()
    assert "teacher_flow" not in plain.split_dataset("train")[0]


def test_a_classical_teacher_labels_a_shifted_pair():
    rng = np.random.default_rng(1)
    from scipy.ndimage import gaussian_filter

    image = gaussian_filter(rng.random((72, 72)), 1.5)
    image = (image - image.min()) / np.ptp(image)
    reference = torch.from_numpy(image[4:68, 4:68].astype(np.float32))[None]
    deformed = torch.from_numpy(image[3:67, 6:70].astype(np.float32))[None]  # deformed(x) = reference(x + (2, -1))
    labels = teacher_labels([{"reference": reference, "deformed": deformed}], DISRegistrar(finest_scale=0), progress=False)
    flow, valid = labels[0]["teacher_flow"], labels[0]["teacher_valid"]
    assert valid[8:-8, 8:-8].float().mean() > 0.9
    assert abs(float(flow[0][valid].mean()) - 2.0) < 0.2 and abs(float(flow[1][valid].mean()) + 1.0) < 0.2


def test_a_teacher_must_be_a_registrar_and_synthetic_warps_refuse_one(tiny_dataset):
    with pytest.raises(ValueError, match="teacher: expected a registrar"):
        RegistrationDataModule(str(tiny_dataset), teacher={"preset": "medium"})
    with pytest.raises(ValueError, match="synthetic warps carry their own flows"):
        SyntheticWarpDataModule(str(tiny_dataset), teacher=_ImageAsFlow())


def test_swapped_pairs_exchange_both_images_and_the_teachers_two_directions(tiny_dataset):
    from usflow.data.datasets import RandomPairSwap

    dm = RegistrationDataModule(str(tiny_dataset), batch_size=2, teacher=_ImageAsFlow(), train_swap=1.0)
    dm.setup()
    item, original = dm.split_dataset("train")[0], dm.split_dataset("train").dataset[0]
    assert torch.equal(item["reference"], original["deformed"]) and torch.equal(item["deformed"], original["reference"])
    assert torch.equal(item["mask_reference"], original["mask_deformed"]) and item["force_reference"] == original["force_deformed"]
    torch.testing.assert_close(item["teacher_flow"], 3.0 * torch.cat([item["deformed"]] * 2))  # the swapped pair's flow
    assert torch.equal(item["teacher_valid"], original["teacher_valid_swapped"])
    assert "flow" not in item and "flow" in original  # the ground truth belongs to one direction
    torch.manual_seed(0)
    half = RandomPairSwap(dm.split_dataset("train").dataset, 0.5)
    swapped = [torch.equal(half[0]["reference"], original["deformed"]) for _ in range(40)]
    assert 5 < sum(swapped) < 35
    with pytest.raises(ValueError, match="train_swap"):
        RegistrationDataModule(str(tiny_dataset), train_swap=1.5)
