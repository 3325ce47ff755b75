"""``usflow.segment``: labels of a trained U-Net from one call, at the network's training size, inside the imaging
region; bad input is a one-line error naming the argument."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

import usflow
from usflow.models.unet import VesselSegmenter

RNG = np.random.default_rng(0)
IMAGE = RNG.random((64, 64)).astype(np.float32)


def _checkpoint(path, image_size):
    """A segmentation checkpoint as train.py writes it (the network record, its weights, its training height)."""
    torch.manual_seed(0)
    net = VesselSegmenter(channels=[8, 16], num_res_units=1).eval()
    record = {"target": "usflow.models.unet.VesselSegmenter", "kwargs": net.config, "image_size": image_size}
    torch.save({"segmenter": record, "state_dict": {f"net.{k}": v for k, v in net.state_dict().items()}}, path)
    return net, path


def test_labels_are_the_networks_prediction_at_the_stored_size(tmp_path):
    net, path = _checkpoint(tmp_path / "best.ckpt", None)
    labels = usflow.segment(IMAGE, checkpoint=path)
    assert labels.shape == (64, 64) and labels.dtype == np.uint8
    np.testing.assert_array_equal(labels, net.predict(torch.from_numpy(IMAGE)[None, None])[0].numpy())
    assert len(np.unique(labels)) > 1  # a real prediction, not a constant
    uint8 = (IMAGE * 255).round().astype(np.uint8)
    assert (usflow.segment(uint8, checkpoint=path) == labels).mean() > 0.99  # the same image as 0–255


def test_the_image_is_segmented_at_the_training_height_and_labelled_at_its_own(tmp_path):
    net, path = _checkpoint(tmp_path / "best.ckpt", 32)
    labels = usflow.segment(IMAGE, checkpoint=path)
    x = torch.from_numpy(IMAGE)[None, None]
    with torch.no_grad():
        logits = F.interpolate(net(F.interpolate(x, size=(32, 32), mode="area")), size=(64, 64), mode="bilinear")
    assert labels.shape == (64, 64)
    np.testing.assert_array_equal(labels, logits.argmax(1)[0].numpy())


def test_labels_outside_the_imaging_region_are_background(tmp_path):
    _, path = _checkpoint(tmp_path / "best.ckpt", None)
    region = np.zeros((64, 64), bool)
    region[8:56, 16:48] = True
    everywhere, inside = usflow.segment(IMAGE, path), usflow.segment(IMAGE, path, region=region)
    assert np.all(inside[~region] == 0) and np.array_equal(inside[region], everywhere[region])
    assert everywhere[~region].any()  # the region did remove labels


def test_bad_input_is_a_one_line_error(tmp_path):
    _, path = _checkpoint(tmp_path / "best.ckpt", None)
    with pytest.raises(ValueError, match=r"image: expected 2-D grayscale"):
        usflow.segment(np.zeros((64, 64, 3), np.float32), path)
    with pytest.raises(ValueError, match=r"image: float images must be finite and within \[0, 1\]"):
        usflow.segment(IMAGE * 3, path)
    with pytest.raises(ValueError, match="region: expected a bool mask of the image's shape"):
        usflow.segment(IMAGE, path, region=np.ones((32, 32), bool))
    with pytest.raises(FileNotFoundError, match="checkpoint=.*missing.ckpt: no such file"):
        usflow.segment(IMAGE, tmp_path / "missing.ckpt")
    torch.save({"registrar": {}, "state_dict": {}}, tmp_path / "uraft.ckpt")
    with pytest.raises(ValueError, match="not a usflow segmentation checkpoint"):
        usflow.segment(IMAGE, tmp_path / "uraft.ckpt")
