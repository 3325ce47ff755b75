"""K_const (Eq 5.1): the flow scaled linearly with force, and the reference's mask warped with its image."""

import pytest
import torch

from usflow.baselines import DISRegistrar, IdentityRegistrar
from usflow.data.format import read_dataset
from usflow.data.synthesis import SynthesisLocations, location_pair
from usflow.eval.synthesis import synthesis_metrics
from usflow.synthesis import ConstantStiffness, ForcePair, NearestRealFrame, scale_flow, warp_mask

from ..conftest import TINY_FORCES


def _location(tiny_dataset, registrar=None):
    sequences = read_dataset(tiny_dataset).split("test")
    return SynthesisLocations(sequences, registrar or IdentityRegistrar(), image_size=64, progress=False)[0]


def test_the_flow_scales_linearly_with_force():
    flow = torch.randn(2, 8, 8)
    scaled = scale_flow(flow, 2.0, 10.0, torch.tensor([2.0, 6.0, 10.0, 18.0]))
    assert scaled.shape == (4, 2, 8, 8)
    assert torch.equal(scaled[0], torch.zeros_like(flow)) and torch.allclose(scaled[2], flow)
    assert torch.allclose(scaled[1], flow / 2) and torch.allclose(scaled[3], 2 * flow)
    with pytest.raises(ValueError, match="force_deformed"):
        scale_flow(flow, 2.0, 2.0, torch.tensor([4.0]))


def test_a_phantom_whose_displacement_is_linear_in_force_is_recovered_at_every_force(tiny_dataset):
    # the tiny dataset's frame at F is its reference warped by (F - 2) / 10 · one smooth field: exactly Eq 5.1
    item = _location(tiny_dataset)
    pair = location_pair(item)
    truth = ForcePair(reference=pair.reference, deformed=pair.deformed, flow=item["gt_flow"],
                      force_reference=pair.force_reference, force_deformed=pair.force_deformed,
                      reference_mask=pair.reference_mask)
    synthesis = ConstantStiffness().generate(truth, item["forces"])
    assert synthesis.images.shape == item["images"].shape and synthesis.masks.shape == item["masks"].shape
    error = (synthesis.images - item["images"]).abs()[..., 4:-4, 4:-4]
    assert float(error.max()) < 3 / 255  # uint8 rounding of the stored frames
    metrics = synthesis_metrics(synthesis, item["images"], item["masks"])
    assert float(metrics["ssim"].min()) > 0.99 and float(metrics["vessel_iou"].min()) > 0.95
    # 12 N lies beyond the pair (10 N): the linear model extrapolates exactly too
    assert float(item["forces"][-1]) == TINY_FORCES[-1] and float(metrics["ssim"][-1]) > 0.99


def test_with_a_registrar_s_flow_the_images_are_close_and_the_reference_is_itself(tiny_dataset):
    item = _location(tiny_dataset, DISRegistrar())
    synthesis = ConstantStiffness().generate(location_pair(item), item["forces"])
    metrics = synthesis_metrics(synthesis, item["images"], item["masks"])
    assert torch.allclose(synthesis.images[0], item["images"][0], atol=1e-6)  # 2 N: zero flow
    assert float(metrics["ssim"].min()) > 0.8 and float(metrics["vessel_iou"].min()) > 0.8


def test_masks_move_with_their_images():
    mask = torch.zeros(32, 32, dtype=torch.int64)
    mask[10:20, 8:16] = 1
    mask[22:26, 18:24] = 2
    flow = torch.zeros(2, 32, 32)
    flow[0] = -3.0  # the deformed image is the reference moved 3 px to the right
    pair = ForcePair(reference=(mask > 0).float()[None], deformed=(mask > 0).float()[None], flow=flow,
                     force_reference=2.0, force_deformed=10.0, reference_mask=mask)
    synthesis = ConstantStiffness().generate(pair, [2.0, 10.0, 18.0])
    for k, shift in enumerate((0, 3, 6)):
        assert torch.equal(synthesis.masks[k], torch.roll(mask, shift, dims=1))
        assert torch.equal(synthesis.images[k, 0] > 0.5, synthesis.masks[k] > 0)  # the image's vessel is the mask's
    assert synthesis.masks.dtype == mask.dtype and set(synthesis.masks.unique().tolist()) == {0, 1, 2}
    assert torch.equal(warp_mask(mask, synthesis.flows), synthesis.masks)


def test_the_nearest_real_frame_is_the_deformed_frame_at_every_force(tiny_dataset):
    item = _location(tiny_dataset)
    pair = location_pair(item)
    synthesis = NearestRealFrame().generate(pair, [4.0, 12.0])
    assert torch.equal(synthesis.images[1], pair.deformed) and torch.equal(synthesis.masks[0], pair.deformed_mask)


def test_a_pair_is_validated_up_front():
    image = torch.rand(1, 16, 16)
    with pytest.raises(ValueError, match="flow must be"):
        ForcePair(reference=image, deformed=image, flow=torch.zeros(2, 8, 8), force_reference=2.0, force_deformed=10.0)
    with pytest.raises(ValueError, match="must exceed"):
        ForcePair(reference=image, deformed=image, flow=torch.zeros(2, 16, 16), force_reference=10.0, force_deformed=2.0)
