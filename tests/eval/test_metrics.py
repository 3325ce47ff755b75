"""Registration metrics on cases with known answers."""

import torch

import numpy as np
import pytest

from usflow.eval.metrics import end_point_error, folding_percent, registration_metrics, vessel_iou, zncc
from usflow.flow import source_inside


def test_end_point_error_region_and_empty_region():
    flow = torch.zeros(1, 2, 8, 8)
    gt = torch.zeros(1, 2, 8, 8)
    gt[:, 0] = 3.0
    gt[:, 1] = 4.0
    assert float(end_point_error(flow, gt)) == 5.0
    assert torch.isnan(end_point_error(flow, gt, torch.zeros(1, 8, 8, dtype=torch.bool))).all()


def test_source_inside_excludes_tissue_from_outside():
    gt = torch.zeros(1, 2, 8, 8)
    gt[:, 1] = 3.0  # every source lies 3 rows below: the last 3 rows come from outside the image
    inside = source_inside(gt)
    assert inside[0, :5].all() and not inside[0, 5:].any()


def test_folding_and_iou():
    h = w = 16
    xs = torch.arange(w, dtype=torch.float32).expand(h, w)
    mirror = torch.stack([-2 * xs, torch.zeros(h, w)])[None]  # x -> -x everywhere
    assert float(folding_percent(mirror)) == 100.0
    mask = torch.zeros(1, h, w, dtype=torch.long)
    mask[:, 4:8, 4:8] = 1
    assert float(vessel_iou(mask, mask, torch.zeros(1, 2, h, w))) == 1.0
    shifted = torch.zeros(1, 2, h, w)
    shifted[:, 0] = 2.0  # warped mask moves 2 px left: overlap 2 of 6 columns
    assert abs(float(vessel_iou(mask, mask, shifted)) - 8 / 24) < 1e-6


def test_registration_metrics_keys_follow_the_batch():
    batch = {"reference": torch.rand(2, 1, 32, 32), "deformed": torch.rand(2, 1, 32, 32)}
    assert set(registration_metrics(batch, torch.zeros(2, 2, 32, 32))) == {"ssim", "folding_pct"}
    batch.update(flow=torch.zeros(2, 2, 32, 32), mask_reference=torch.ones(2, 32, 32, dtype=torch.long), mask_deformed=torch.ones(2, 32, 32, dtype=torch.long))
    out = registration_metrics(batch, torch.zeros(2, 2, 32, 32))
    assert set(out) == {"ssim", "folding_pct", "epe", "epe_vessel", "vessel_iou"} and out["epe"].shape == (2,)


def test_zncc_eq_3_11():
    rng = np.random.default_rng(0)
    a = rng.random((32, 32))
    assert zncc(a, a) == pytest.approx(1.0)
    assert zncc(a, -a) == pytest.approx(-1.0)
    assert zncc(a, 3 * a + 7) == pytest.approx(1.0)  # invariant to gain and offset
    assert abs(zncc(a, rng.random((32, 32)))) < 0.1
    assert zncc(a, np.ones((32, 32))) == 0.0
    mask = np.zeros((32, 32), bool)
    mask[:16] = True
    b = a.copy()
    b[16:] = rng.random((16, 32))  # differs only outside the mask
    assert zncc(a, b, mask) == pytest.approx(1.0) and zncc(a, b) < 0.9
    with pytest.raises(ValueError, match="one shape"):
        zncc(a, a[:-1])


def test_end_point_error_leaves_out_undefined_ground_truth():
    gt = torch.zeros(1, 2, 4, 4)
    gt[:, :, :2] = float("nan")  # undefined (a needle shaft, below the pleura)
    flow = torch.ones(1, 2, 4, 4)
    assert torch.allclose(end_point_error(flow, gt), torch.tensor([2 ** 0.5]))
    assert torch.isnan(end_point_error(flow, torch.full_like(gt, float("nan")))).all()
