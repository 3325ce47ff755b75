"""SegmentationLoss: MONAI's DiceCELoss in logged parts, near zero for a perfect prediction, and a U-Net learning
disks with it."""

import pytest
import torch
from monai.losses import DiceCELoss

from usflow.eval.segmentation import vessel_iou
from usflow.losses.segmentation import SegmentationLoss
from usflow.models.unet import VesselSegmenter


def _disks(n: int = 4, size: int = 32, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """Bright disks of random centre and radius on noise: images ``(n, 1, size, size)``, masks ``(n, size, size)``."""
    g = torch.Generator().manual_seed(seed)
    yy, xx = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    centres = 8 + torch.rand(n, 2, generator=g) * (size - 16)
    radii = 4 + torch.rand(n, generator=g) * 4
    masks = ((yy - centres[:, 0, None, None]) ** 2 + (xx - centres[:, 1, None, None]) ** 2 < radii[:, None, None] ** 2)
    images = 0.3 * torch.rand(n, 1, size, size, generator=g) + 0.5 * masks[:, None]
    return images, masks.long()


def test_the_sum_of_the_parts_is_monai_dice_ce():
    torch.manual_seed(0)
    logits, target = torch.randn(2, 3, 16, 16), torch.randint(0, 3, (2, 16, 16))
    terms = SegmentationLoss(dice_weight=0.7, ce_weight=1.3)(logits, target)
    expected = DiceCELoss(to_onehot_y=True, softmax=True, lambda_dice=0.7, lambda_ce=1.3)(logits, target[:, None])
    torch.testing.assert_close(terms["loss"], expected)
    torch.testing.assert_close(terms["loss"], 0.7 * terms["dice"] + 1.3 * terms["ce"])


def test_a_perfect_prediction_costs_almost_nothing():
    target = _disks()[1]
    logits = 20.0 * torch.nn.functional.one_hot(target, 2).permute(0, 3, 1, 2).float()
    terms = SegmentationLoss()(logits, target)
    assert terms["ce"] < 1e-6 and terms["dice"] < 1e-4
    wrong = SegmentationLoss()(-logits, target)
    assert wrong["ce"] > 10 and wrong["dice"] > 0.9


def test_a_unet_learns_disks_with_it():
    torch.manual_seed(0)
    images, masks = _disks()
    net = VesselSegmenter(mode="vessel", channels=(8, 16), num_res_units=1)
    loss = SegmentationLoss()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-2)
    history = []
    for _ in range(30):
        terms = loss(net(images), net.targets(masks))
        optimizer.zero_grad()
        terms["loss"].backward()
        optimizer.step()
        history.append(terms["loss"].item())
    assert history[-1] < 0.25 * history[0]
    assert vessel_iou(net.predict(images), masks).min() > 0.8


@pytest.mark.parametrize("kwargs, message", [
    ({"dice_weight": -1.0}, "dice_weight: expected a finite weight >= 0"),
    ({"ce_weight": float("nan")}, "ce_weight"),
    ({"dice_weight": 0.0, "ce_weight": 0.0}, "at least one weight > 0"),
])
def test_invalid_weights_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SegmentationLoss(**kwargs)


def test_mismatched_or_float_targets_are_one_line_errors():
    loss = SegmentationLoss()
    with pytest.raises(ValueError, match="logits, target"):
        loss(torch.randn(2, 3, 8, 8), torch.zeros(2, 8, 9, dtype=torch.long))
    with pytest.raises(ValueError, match="target: expected integer class indices"):
        loss(torch.randn(2, 3, 8, 8), torch.zeros(2, 8, 8))
