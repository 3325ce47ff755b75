"""Segmentation metrics: IoU and Dice against hand-computed masks, empty classes, force bins."""

import pytest
import torch

from usflow.eval.segmentation import FORCE_BINS, class_iou, force_bin, segmentation_metrics, vessel_iou


def _pair() -> tuple[torch.Tensor, torch.Tensor]:
    """Three 4x4 images (prediction, truth), cases of the docstrings below."""
    pred, truth = torch.zeros(3, 4, 4, dtype=torch.long), torch.zeros(3, 4, 4, dtype=torch.long)
    truth[0, :2, :2] = 1  # 4 vein pixels; 6 predicted, those 4 among them: IoU 4/6, Dice 8/10; no artery anywhere
    pred[0, :2, :3] = 1
    truth[1, 0, 0] = 2    # an artery pixel missed, nothing predicted: vessel 0, vein (both empty) 1, artery 0
    pred[2, 0, 0] = 1     # a vein predicted where the truth has no vessel: vessel 0, vein 0, artery (both empty) 1
    return pred, truth


def test_iou_and_dice_of_hand_computed_masks():
    values = segmentation_metrics(*_pair())
    torch.testing.assert_close(values["vessel_iou"], torch.tensor([4 / 6, 0.0, 0.0]))
    torch.testing.assert_close(values["dice"], torch.tensor([0.8, 0.0, 0.0]))
    torch.testing.assert_close(values["iou_vein"], torch.tensor([4 / 6, 1.0, 0.0]))
    torch.testing.assert_close(values["dice_vein"], torch.tensor([0.8, 1.0, 0.0]))
    torch.testing.assert_close(values["iou_artery"], torch.tensor([1.0, 0.0, 1.0]))
    assert set(segmentation_metrics(*_pair(), per_class=False)) == {"vessel_iou", "dice"}


def test_an_image_without_vessels_predicted_empty_scores_one():
    empty = torch.zeros(2, 8, 8, dtype=torch.long)
    assert vessel_iou(empty, empty).tolist() == [1.0, 1.0]
    one_pixel = empty.clone()
    one_pixel[1, 3, 3] = 2
    assert vessel_iou(one_pixel, empty).tolist() == [1.0, 0.0]
    assert vessel_iou(empty, one_pixel).tolist() == [1.0, 0.0]
    assert class_iou(empty, one_pixel)[1].tolist() == [63 / 64, 1.0, 0.0]  # background, vein, artery


def test_a_two_class_prediction_is_scored_on_every_vessel():
    truth = torch.tensor([[[0, 1, 2, 2]]])
    assert vessel_iou(torch.tensor([[[0, 1, 1, 0]]]), truth).item() == pytest.approx(2 / 3)


def test_force_bins_tile_one_to_twenty_three_newtons():
    assert FORCE_BINS == ((2, 6), (8, 12), (14, 18), (20, 22))
    cases = {2.0: "2–6 N", 1.1: "2–6 N", 7.0: "2–6 N", 7.1: "8–12 N", 10.0: "8–12 N", 13.0: "8–12 N",
             13.5: "14–18 N", 19.0: "14–18 N", 19.2: "20–22 N", 23.0: "20–22 N", 1.0: None, 0.0: None, 23.5: None}
    assert {f: force_bin(f) for f in cases} == cases


def test_invalid_label_images_are_one_line_errors():
    labels = torch.zeros(1, 4, 4, dtype=torch.long)
    with pytest.raises(ValueError, match="pred, truth: expected label images"):
        vessel_iou(labels, labels[:, :3])
    with pytest.raises(ValueError, match="pred, truth: expected integer labels"):
        vessel_iou(labels.float(), labels)
    with pytest.raises(ValueError, match=r"labels: expected values in \[0, 3\)"):
        class_iou(labels + 3, labels)
