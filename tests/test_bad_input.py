"""Bad user input fails with one line naming the file or argument and what was expected, never a message from
inside torch, PIL, OpenCV or numpy: datasets on disk, ``usflow.register`` / ``usflow.segment``, weights files, and
Hydra overrides. Inputs that are only unusual (RGB or 16-bit frames, images of odd sizes) are converted or padded."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

import usflow
from usflow.data.datamodules import RegistrationDataModule
from usflow.data.datasets import ForcePairDataset, ForceSequenceDataset, PairSpec, SegmentationDataset
from usflow.data.format import DatasetFormatError, DatasetInfo, read_dataset, write_dataset_info, write_sequence
from usflow.models.flownet import FlowNetRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.models.unet import VesselSegmenter

from .conftest import save_registrar

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_URAFT = ROOT / "weights" / "uraft.pt"
SIZE = 64
FORCES = [2.0, 4.0, 6.0, 8.0]


def one_line(excinfo, *fragments: str) -> str:
    """The error's message: one line holding every fragment (the file or argument, what was expected)."""
    message = str(excinfo.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def _frames(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [(rng.random((SIZE, SIZE)) * 255).astype(np.uint8) for _ in range(n)]


def _masks(n: int) -> list[np.ndarray]:
    mask = np.zeros((SIZE, SIZE), np.uint8)
    mask[16:32, 16:32], mask[40:56, 8:24] = 1, 2
    return [mask] * n


def _dataset(root: Path, splits=("train",)) -> Path:
    """A 64 px dataset: one sequence per split of len(FORCES) frames, with masks and (zero) flows."""
    write_dataset_info(root, DatasetInfo(image_size=(SIZE, SIZE), pixel_spacing_mm=0.2))
    n = len(FORCES)
    for k, split in enumerate(splits):
        write_sequence(root / split / f"seq_{k}", _frames(n, seed=k), FORCES, masks=_masks(n),
                       flows=[np.zeros((SIZE, SIZE, 2), np.float32)] * n)
    return root


@pytest.fixture
def dataset(tmp_path) -> Path:
    return _dataset(tmp_path / "ds")


def _seq(root: Path) -> Path:
    return root / "train" / "seq_0"


def _truncate(path: Path) -> None:
    """Cut a valid file in half (as an interrupted copy leaves it)."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _write_meta(root: Path, header: str, rows: list[str]) -> None:
    (_seq(root) / "meta.csv").write_text("\n".join([header, *rows]) + "\n")


# ------------------------------------------------------------------------------------------- dataset loading


def test_missing_png_names_the_file(dataset):
    (_seq(dataset) / "frames" / "000002.png").unlink()
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames/000002.png: missing (listed in meta.csv)")


def test_corrupt_png_names_the_file(dataset):
    (_seq(dataset) / "frames" / "000002.png").write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames/000002.png: expected a complete PNG image, got a file that is not an image")


def test_truncated_png_names_the_file_when_the_dataset_is_read(dataset):
    _truncate(_seq(dataset) / "frames" / "000002.png")
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames/000002.png: expected a complete PNG image, got a truncated or corrupt one")


def test_truncated_png_read_later_by_a_pair_names_the_file(dataset):
    """A frame truncated after reading (the header still opens) fails when a pair loads it, naming the file."""
    sequences = read_dataset(dataset).split("train")
    pairs = ForcePairDataset(sequences, PairSpec(reference_force_n=2.0, deformed_force_n=8.0))
    assert pairs.pairs == [(0, 0, 3)]
    _truncate(_seq(dataset) / "frames" / "000003.png")
    with pytest.raises(DatasetFormatError) as excinfo:
        pairs[0]
    one_line(excinfo, "seq_0/frames/000003.png: expected a complete PNG image, got a truncated or corrupt one",
             "image file is truncated")


@pytest.mark.parametrize("part, name, load", [("masks", "000001.png", "load_mask"), ("flow", "000001.npy", "load_flow")])
def test_truncated_mask_or_flow_read_later_names_the_file(dataset, part, name, load):
    seq = read_dataset(dataset).split("train")[0]
    _truncate(_seq(dataset) / part / name)
    with pytest.raises(DatasetFormatError) as excinfo:
        getattr(seq, load)(1)
    one_line(excinfo, f"seq_0/{part}/{name}: expected a ", "truncated")


def test_frames_of_mixed_sizes_are_refused(dataset):
    Image.fromarray(np.zeros((32, 48), np.uint8)).save(_seq(dataset) / "frames" / "000001.png")
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames/000001.png: image is 32x48, dataset.json says 64x64")


def test_meta_without_force_column_is_refused(dataset):
    _write_meta(dataset, "frame,time_s", [f"{i},{0.1 * i}" for i in range(4)])
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/meta.csv: missing column(s) force_n")


@pytest.mark.parametrize("force, expected", [
    ("nan", "line 4: force_n='nan' is not finite"),
    ("-3.5", "line 4: force_n: expected a pressing force >= 0 N, got -3.5"),
    ("heavy", "line 4: force_n='heavy' is not a number"),
])
def test_bad_force_values_name_the_line(dataset, force, expected):
    _write_meta(dataset, "frame,force_n", ["0,2", "1,4", f"2,{force}", "3,8"])
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, f"seq_0/meta.csv: {expected}")


def test_meta_listing_fewer_frames_than_the_images_is_refused(dataset):
    _write_meta(dataset, "frame,force_n", ["0,2", "1,4", "2,6"])
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames: expected one file per meta.csv row (3), got 1 more not listed there (e.g. 000003.png)")


def test_meta_listing_more_frames_than_the_images_is_refused(dataset):
    _write_meta(dataset, "frame,force_n", ["0,2", "1,4", "2,6", "3,8", "4,10"])
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/frames/000004.png: missing (listed in meta.csv)")


def test_mask_of_another_size_than_the_frames_is_refused(dataset):
    Image.fromarray(np.zeros((SIZE, 32), np.uint8)).save(_seq(dataset) / "masks" / "000002.png")
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/masks/000002.png: image is 64x32, dataset.json says 64x64")


def test_mask_with_unknown_labels_is_refused_when_loaded(dataset):
    """Reading checks a mask's file, not its pixels; loading it (here by a segmentation sample) checks its labels."""
    bad = _masks(1)[0].copy()
    bad[0, :3] = (3, 255, 7)
    Image.fromarray(bad).save(_seq(dataset) / "masks" / "000002.png")
    seq = read_dataset(dataset).split("train")[0]
    with pytest.raises(DatasetFormatError) as excinfo:
        SegmentationDataset([seq])[2]
    one_line(excinfo, "seq_0/masks/000002.png: expected mask labels 0 (background), 1 (vein), 2 (artery), got 3, 7, 255")
    assert set(np.unique(seq.load_mask(1))) == {0, 1, 2}  # the other masks load


@pytest.mark.parametrize("flow", [np.zeros((SIZE, SIZE, 3), np.float32), np.zeros((32, SIZE, 2), np.float32),
                                  np.zeros((SIZE, SIZE, 2), np.float64), np.zeros((SIZE, SIZE, 2), np.int16)],
                         ids=["3-channels", "32-rows", "float64", "int16"])
def test_flow_of_the_wrong_shape_or_dtype_is_refused(dataset, flow):
    np.save(_seq(dataset) / "flow" / "000001.npy", flow)
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(dataset)
    one_line(excinfo, "seq_0/flow/000001.npy: expected float32 (64, 64, 2), got", f"{flow.dtype} {flow.shape}")


def test_an_empty_split_is_named(tmp_path):
    root = _dataset(tmp_path / "ds", splits=("train", "test"))
    (root / "val").mkdir()  # a split folder without any sequence folder
    with pytest.raises(DatasetFormatError) as excinfo:
        read_dataset(root).split("val")
    one_line(excinfo, f"{root}: no split 'val': expected a folder val/ holding at least one <sequence>/ folder",
             "found split(s): test, train")
    with pytest.raises(DatasetFormatError) as excinfo:  # as training asks for it
        RegistrationDataModule(str(root)).val_dataloader()
    one_line(excinfo, f"{root}: no split 'val'")


@pytest.mark.parametrize("build", [
    lambda: ForcePairDataset([], PairSpec()),
    lambda: ForcePairDataset([], PairSpec(), crop_size=32),
    lambda: ForceSequenceDataset([], length=2),
    lambda: SegmentationDataset([]),
], ids=["pairs", "cropped-pairs", "windows", "segmentation"])
def test_a_dataset_of_no_sequence_is_refused(build):
    with pytest.raises(ValueError) as excinfo:
        build()
    one_line(excinfo, "sequences: expected at least one sequence, got none")


def test_rgb_and_16_bit_frames_become_float_grayscale_with_one_log_note(tmp_path, caplog):
    rng = np.random.default_rng(3)
    gray = (rng.random((SIZE, SIZE)) * 255).astype(np.uint8)
    rgb = (rng.random((2, SIZE, SIZE, 3)) * 255).astype(np.uint8)
    deep = (rng.random((SIZE, SIZE)) * 65535).astype(np.uint16)
    root = tmp_path / "ds"
    write_dataset_info(root, DatasetInfo(image_size=(SIZE, SIZE), pixel_spacing_mm=0.2))
    write_sequence(root / "train" / "seq_0", [gray, rgb[0], rgb[1], gray], FORCES)
    Image.fromarray(deep).save(root / "train" / "seq_0" / "frames" / "000003.png")
    write_sequence(root / "train" / "seq_1", _frames(4), FORCES)  # 8-bit only: no note
    assert Image.open(root / "train" / "seq_0" / "frames" / "000003.png").mode == "I;16"

    with caplog.at_level(logging.INFO, logger="usflow"):
        seq = read_dataset(root).split("train")[0]
        images = [seq.load_image(i) for i in range(4)]
    notes = [r.getMessage() for r in caplog.records if r.name.startswith("usflow")]
    assert len(notes) == 1, notes  # once for the sequence, none per frame loaded
    assert "seq_0/frames" in notes[0] and "2 RGB colour frame(s)" in notes[0] and "1 16-bit grayscale frame(s)" in notes[0]
    assert all(im.dtype == np.float32 and im.shape == (SIZE, SIZE) and 0 <= im.min() <= im.max() <= 1 for im in images)
    np.testing.assert_array_equal(images[0], gray / np.float32(255))
    luma = rgb.astype(np.float64) @ [0.299, 0.587, 0.114] / 255  # ITU-R BT.601
    np.testing.assert_allclose(images[1], luma[0], atol=0.6 / 255)  # Pillow rounds the luma to 8 bits
    np.testing.assert_allclose(images[2], luma[1], atol=0.6 / 255)
    np.testing.assert_allclose(images[3], deep / 65535, rtol=1e-6)


# ------------------------------------------------------------------------------------------- register / segment

GOOD = np.random.default_rng(5).random((SIZE, SIZE)).astype(np.float32)


@pytest.mark.parametrize("reference, deformed, fragments", [
    (np.full((SIZE, SIZE), np.nan, np.float32), GOOD, ["reference: float images must be finite", f"got {SIZE * SIZE} NaN"]),
    (GOOD, np.zeros((0, 0), np.float32), ["deformed: expected a non-empty grayscale image (H, W), got shape (0, 0)"]),
    (np.zeros((SIZE, SIZE, 3), np.float32), GOOD, ["reference: expected 2-D grayscale image (H, W), got shape (64, 64, 3)"]),
    (GOOD, GOOD[:, :48], ["deformed: expected the shape of reference (64, 64), got (64, 48)"]),
], ids=["nan", "empty", "3-d", "two-shapes"])
def test_register_refuses_bad_images_naming_the_argument(reference, deformed, fragments):
    with pytest.raises(ValueError) as excinfo:
        usflow.register(reference, deformed, method="farneback")
    one_line(excinfo, *fragments)


def test_register_batch_names_its_own_arguments():
    with pytest.raises(ValueError) as excinfo:
        usflow.register_batch(np.stack([GOOD, GOOD]), np.stack([GOOD, GOOD, GOOD]), method="farneback")
    one_line(excinfo, "deformeds: expected the shape of references (2, 64, 64), got (3, 64, 64)")


@pytest.mark.parametrize("method, checkpoint", [("farneback", None), ("uraft", SHIPPED_URAFT)])
@pytest.mark.parametrize("shape", [(100, 90), (40, 24)])
def test_register_pads_images_of_any_size(method, checkpoint, shape):
    """Smaller than 128 px and not multiples of 8: padded (by the network), not refused; the flow has their shape."""
    rng = np.random.default_rng(0)
    reference = rng.random(shape).astype(np.float32)
    flow = usflow.register(reference, np.roll(reference, 1, axis=1), method=method,
                           checkpoint=None if checkpoint is None else str(checkpoint))
    assert flow.shape == (*shape, 2) and flow.dtype == np.float32 and np.isfinite(flow).all()


def _unet_checkpoint(path: Path) -> Path:
    """A segmentation checkpoint as train.py model=unet writes it (record and weights), untrained."""
    torch.manual_seed(0)
    net = VesselSegmenter(channels=[8, 16], num_res_units=1)
    record = {"target": "usflow.models.unet.VesselSegmenter", "kwargs": net.config, "image_size": None}
    torch.save({"segmenter": record, "state_dict": {f"net.{k}": v for k, v in net.state_dict().items()}}, path)
    return path


@pytest.mark.parametrize("image, region, fragments", [
    (np.full((SIZE, SIZE), np.nan, np.float32), None, ["image: float images must be finite", "NaN"]),
    (np.zeros((0, 0), np.float32), None, ["image: expected a non-empty grayscale image (H, W), got shape (0, 0)"]),
    (np.zeros((SIZE, SIZE, 3), np.float32), None, ["image: expected 2-D grayscale image (H, W), got shape (64, 64, 3)"]),
    (GOOD, np.ones((32, 32), bool), ["region: expected a bool mask of the image's shape (64, 64), got bool (32, 32)"]),
], ids=["nan", "empty", "3-d", "two-shapes"])
def test_segment_refuses_bad_images_naming_the_argument(tmp_path, image, region, fragments):
    checkpoint = _unet_checkpoint(tmp_path / "best.ckpt")
    with pytest.raises(ValueError) as excinfo:
        usflow.segment(image, checkpoint, region=region)
    one_line(excinfo, *fragments)


# ------------------------------------------------------------------------------------------- checkpoints, weights

# Every public reader of a weights file: the argument it names, and how to call it with a path
READERS = {
    "register": ("checkpoint", lambda path: usflow.register(GOOD, GOOD, method="uraft", checkpoint=str(path))),
    "segment": ("checkpoint", lambda path: usflow.segment(GOOD, path)),
    "raft": ("model.net.pretrained", lambda path: RAFTRegistrar(pretrained=str(path))),
    "flownet": ("model.net.pretrained", lambda path: FlowNetRegistrar(pretrained=str(path))),
}


@pytest.mark.parametrize("reader", READERS)
def test_missing_weights_file_names_the_argument(tmp_path, reader):
    argument, read = READERS[reader]
    with pytest.raises(FileNotFoundError) as excinfo:
        read(tmp_path / "missing.pt")
    one_line(excinfo, f"{argument}={tmp_path / 'missing.pt'}: no such file (expected a ")


@pytest.mark.parametrize("reader", READERS)
def test_corrupt_weights_file_names_the_argument(tmp_path, reader):
    argument, read = READERS[reader]
    path = tmp_path / "corrupt.pt"
    path.write_bytes(np.random.default_rng(0).bytes(4000))
    with pytest.raises(ValueError) as excinfo:
        read(path)
    one_line(excinfo, f"{argument}={path}: expected a ", "got a file torch cannot read")


def test_segmentation_checkpoint_given_to_register(tmp_path):
    path = _unet_checkpoint(tmp_path / "best.ckpt")
    with pytest.raises(ValueError) as excinfo:
        usflow.register(GOOD, GOOD, method="uraft", checkpoint=str(path))
    one_line(excinfo, f"checkpoint={path}: expected a usflow registration checkpoint or weights file",
             "got a usflow segmentation checkpoint (for usflow.segment)")


def test_registration_weights_given_to_segment():
    with pytest.raises(ValueError) as excinfo:
        usflow.segment(GOOD, SHIPPED_URAFT)
    one_line(excinfo, f"checkpoint={SHIPPED_URAFT}: not a usflow segmentation checkpoint",
             "got a usflow registration checkpoint or weights file (for usflow.register)")


def test_checkpoint_of_another_network_given_as_pretrained_weights(tmp_path):
    unet = _unet_checkpoint(tmp_path / "best.ckpt")
    with pytest.raises(ValueError) as excinfo:
        RAFTRegistrar(pretrained=str(unet))
    one_line(excinfo, f"model.net.pretrained={unet}: expected a torchvision raft_small state dict or a usflow "
             "checkpoint of a RAFT ('net.raft.' weights), got a usflow segmentation checkpoint")
    with pytest.raises(ValueError) as excinfo:
        FlowNetRegistrar(pretrained=str(SHIPPED_URAFT))
    one_line(excinfo, f"model.net.pretrained={SHIPPED_URAFT}: expected a usflow checkpoint or weights file of a "
             "FlowNet (no 'net.flownet.' weights), got a usflow registration checkpoint")


def test_weights_of_another_shape_are_one_line(tmp_path):
    """Keys that match at other shapes (another variant or width) are named, not torch's many-line message."""
    state = RAFTRegistrar(num_iters=1).raft.state_dict()
    state["feature_encoder.convnormrelu.0.weight"] = torch.zeros(64, 3, 7, 7)  # raft_large's first layer
    torch.save(state, tmp_path / "large_stem.pth")
    with pytest.raises(ValueError) as excinfo:
        RAFTRegistrar(pretrained=str(tmp_path / "large_stem.pth"))
    one_line(excinfo, "does not match raft_small (0 missing, 0 unexpected, 1 of another shape; "
             "'feature_encoder.convnormrelu.0.weight' is (64, 3, 7, 7), expected (32, 3, 7, 7))")

    path = Path(save_registrar(FlowNetRegistrar(width=0.25), tmp_path / "flownet.pt"))
    weights = torch.load(path, weights_only=True)
    weights["registrar"]["kwargs"]["width"] = 0.125  # a record that does not describe its weights
    torch.save(weights, path)
    with pytest.raises(ValueError) as excinfo:
        usflow.register(GOOD, GOOD, method="flownet", checkpoint=str(path))
    one_line(excinfo, f"checkpoint={path}: does not match the FlowNetRegistrar it records", "of another shape")


# ------------------------------------------------------------------------------------------- Hydra overrides


def test_an_unknown_hydra_option_exits_with_hydras_message():
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"} | {"USFLOW_ROOT": str(ROOT)}
    result = subprocess.run([sys.executable, "train.py", "nosuchkey=1"], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode != 0
    assert "Could not override 'nosuchkey'" in result.stderr + result.stdout, result.stderr[-2000:]
    assert "Traceback" not in result.stderr


def test_an_unknown_config_choice_is_hydras_one_line_error(tmp_path):
    from hydra.errors import MissingConfigException

    from usflow.cli.common import compose_config

    with pytest.raises(MissingConfigException, match="Could not find 'model/nosuchmodel'") as raised:
        compose_config(ROOT / "configs", "train", ["model=nosuchmodel"], tmp_path)
    assert str(raised.value).splitlines()[0].startswith("In 'train': Could not find 'model/nosuchmodel'")
