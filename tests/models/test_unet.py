"""VesselSegmenter: output shapes in both label modes, any input size, label merging, rebuilding from its config."""

import pytest
import torch

from usflow.models.unet import VesselSegmenter

DEFAULT_PARAMETERS = {"classes": 401_940, "vessel": 401_605}


def _count(net: torch.nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


@pytest.mark.parametrize("mode", ["classes", "vessel"])
def test_default_parameter_count(mode):
    assert _count(VesselSegmenter(mode=mode)) == DEFAULT_PARAMETERS[mode]


@pytest.mark.parametrize("mode, n_classes", [("classes", 3), ("vessel", 2)])
def test_logits_and_predictions_have_the_input_size_in_both_modes(mode, n_classes):
    net = VesselSegmenter(mode=mode, channels=(8, 16, 32)).eval()
    image = torch.rand(2, 1, 32, 48)
    assert net(image).shape == (2, n_classes, 32, 48)
    labels = net.predict(image)
    assert labels.shape == (2, 32, 48) and labels.dtype == torch.int64
    assert 0 <= labels.min() and labels.max() < n_classes


def test_odd_sizes_are_padded_and_cropped_back():
    net = VesselSegmenter(channels=(8, 16, 32)).eval()  # halves twice: multiples of 4 inside
    for h, w in ((33, 50), (37, 37), (5, 9)):
        assert net(torch.rand(1, 1, h, w)).shape == (1, 3, h, w)
    image = torch.rand(1, 1, 30, 30)
    # a size that needs padding sees the image extended by its edge pixels: the crop of that input's logits
    padded = torch.nn.functional.pad(image, (0, 2, 0, 2), mode="replicate")
    torch.testing.assert_close(net(image), net(padded)[..., :30, :30])


def test_targets_merge_vein_and_artery_in_vessel_mode():
    mask = torch.tensor([[[0, 1, 2], [2, 1, 0]]])
    assert VesselSegmenter(mode="vessel", channels=(8, 16)).targets(mask).tolist() == [[[0, 1, 1], [1, 1, 0]]]
    classes = VesselSegmenter(mode="classes", channels=(8, 16)).targets(mask.to(torch.uint8))
    assert classes.dtype == torch.int64 and classes.tolist() == mask.tolist()


def test_config_rebuilds_the_network():
    net = VesselSegmenter(mode="vessel", channels=[8, 16], num_res_units=1, dropout=0.1)
    rebuilt = VesselSegmenter(**net.config)
    rebuilt.load_state_dict(net.state_dict())
    image = torch.rand(1, 1, 16, 16)
    torch.testing.assert_close(rebuilt.eval()(image), net.eval()(image))
    assert net.config == {"mode": "vessel", "channels": [8, 16], "num_res_units": 1, "dropout": 0.1}


@pytest.mark.parametrize("kwargs, message", [
    ({"mode": "veins"}, "mode: expected one of"),
    ({"channels": (16,)}, "channels: expected at least 2"),
    ({"channels": (16, 0)}, "channels: expected at least 2 positive"),
    ({"num_res_units": -1}, "num_res_units"),
    ({"dropout": 1.0}, "dropout"),
])
def test_invalid_arguments_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        VesselSegmenter(**kwargs)


def test_invalid_inputs_are_one_line_errors():
    net = VesselSegmenter(channels=(8, 16))
    with pytest.raises(ValueError, match=r"image: expected a batch \(B, 1, H, W\)"):
        net(torch.rand(1, 3, 16, 16))
    with pytest.raises(ValueError, match="mask: expected labels 0"):
        net.targets(torch.tensor([[[0, 3]]]))
    with pytest.raises(ValueError, match="mask: expected integer labels"):
        net.targets(torch.zeros(1, 2, 2))
