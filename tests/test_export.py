"""usflow.export: the shipped U-RAFT as ONNX, run by onnxruntime on the CPU, gives the torch network's flow.

The pair is a real clinical crop (ge_lymph of tests/fixtures/real_frames.npz) and the same crop moved by
(x −1, y +2) px. Measured on it at 128×128 with the network shipped before (weights/uraft_us_seed1.pt;
onnxruntime 1.32, torch 2.14.1, one thread): max |ONNX − torch|
8.1e-6 px and mean 7.8e-7 px at 1 iteration, 7.9e-6 / 8.0e-7 px at the shipped 6 (at most 1.9e-5 / 3.7e-6 px
on the other two crops); the tolerances below leave a margin of 50× or more for other CPUs' kernels.
"""

import contextlib
import io
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from usflow.baselines import IdentityRegistrar
from usflow.export import export_onnx, main
from usflow.registration import load_registrar

from .conftest import save_registrar

WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"
REAL_FRAMES = Path(__file__).parent / "fixtures" / "real_frames.npz"
SIZE = 128
SHIFT_PX = (-1.0, 2.0)  # (x, y): deformed(x) = reference(x + shift)
MAX_ABS_PX, MEAN_ABS_PX = 1e-3, 1e-4


@pytest.fixture(scope="module")
def pair() -> tuple[torch.Tensor, torch.Tensor]:
    """``(deformed, reference)``, each ``(1, 1, SIZE, SIZE)`` in [0, 1]: two crops of a real frame, SHIFT_PX apart."""
    with np.load(REAL_FRAMES) as frames:
        frame = frames["ge_lymph"].astype(np.float32) / 255.0
    top, left = 48, 64
    dx, dy = (int(s) for s in SHIFT_PX)
    crop = lambda y, x: torch.from_numpy(np.ascontiguousarray(frame[y : y + SIZE, x : x + SIZE]))[None, None]  # noqa: E731
    return crop(top + dy, left + dx), crop(top, left)


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> tuple[dict[int | None, Path], str]:
    """The shipped network as ONNX at SIZE × SIZE, by number of iterations (``None``: the file's own, through
    :func:`export_onnx`; 1: through the command line), and what the command line printed."""
    folder = tmp_path_factory.mktemp("onnx")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        main([str(WEIGHTS), str(folder / "uraft_1.onnx"), "--height", str(SIZE), "--width", str(SIZE), "--num-iters", "1"])
    shipped = export_onnx(WEIGHTS, folder / "uraft.onnx", height=SIZE, width=SIZE)
    return {1: folder / "uraft_1.onnx", None: shipped}, printed.getvalue()


def onnx_flow(path: Path, deformed: torch.Tensor, reference: torch.Tensor) -> np.ndarray:
    """onnxruntime's ``flow`` ``(1, 2, H, W)`` of the model at ``path`` (CPU, one thread)."""
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    assert [(i.name, i.shape, i.type) for i in session.get_inputs()] == [
        (name, [1, 1, SIZE, SIZE], "tensor(float)") for name in ("deformed", "reference")]
    assert [(o.name, o.shape) for o in session.get_outputs()] == [("flow", [1, 2, SIZE, SIZE])]
    return session.run(["flow"], {"deformed": deformed.numpy(), "reference": reference.numpy()})[0]


@pytest.mark.parametrize("num_iters", [1, None], ids=["1_iteration", "shipped_iteration_count"])
def test_onnxruntime_gives_the_torch_networks_flow(models, pair, num_iters):
    flow = onnx_flow(models[0][num_iters], *pair)
    with torch.no_grad():
        expected = load_registrar(WEIGHTS, num_iters=num_iters)(*pair).numpy()
    assert flow.dtype == np.float32 and flow.shape == expected.shape == (1, 2, SIZE, SIZE)
    # the network sees the motion (a zero flow misses it by 2 px), so that the comparison below is not of two zeros
    np.testing.assert_allclose(expected[0].mean(axis=(1, 2)), SHIFT_PX, atol=1.0)
    difference = np.abs(flow - expected)
    assert difference.max() < MAX_ABS_PX and difference.mean() < MEAN_ABS_PX, (difference.max(), difference.mean())


def test_the_command_line_prints_where_it_wrote_and_the_size(models):
    paths, printed = models
    size_mib = paths[1].stat().st_size / 2**20
    assert printed == f"wrote {paths[1]} ({size_mib:.1f} MiB)\n" and size_mib > 1


def test_refuses_an_existing_output_file(tmp_path, capsys):
    out = tmp_path / "uraft.onnx"
    out.write_bytes(b"an earlier export")
    with pytest.raises(FileExistsError, match="uraft.onnx: exists"):
        export_onnx(WEIGHTS, out, height=SIZE, width=SIZE)
    with pytest.raises(SystemExit):
        main([str(WEIGHTS), str(out)])
    assert capsys.readouterr().err.splitlines()[-1].endswith("uraft.onnx: exists; results are never written over "
                                                             "(choose a new output folder)")
    assert out.read_bytes() == b"an earlier export" and sorted(p.name for p in tmp_path.iterdir()) == ["uraft.onnx"]


def checkpoint_path(name: str, folder: Path) -> Path:
    """"uraft": the shipped weights; "identity.pt": a registrar that is no RAFT, saved in ``folder``; else a
    missing file there."""
    if name == "uraft":
        return WEIGHTS
    if name == "identity.pt":
        return Path(save_registrar(IdentityRegistrar(), folder / name))
    return folder / name


@pytest.mark.parametrize("checkpoint, kwargs, error, message", [
    ("missing.pt", {}, FileNotFoundError, r"^checkpoint=.*missing\.pt: no such file \(expected a usflow registration"),
    ("identity.pt", {}, ValueError, r"^checkpoint=.*identity\.pt: expected a U-RAFT network alone \(RAFTRegistrar\), "
                                    r"got IdentityRegistrar$"),
    ("uraft", {"height": 8}, ValueError, r"^height: expected at least 16 px, got 8$"),
    ("uraft", {"width": 15}, ValueError, r"^width: expected at least 16 px, got 15$"),
    ("uraft", {"num_iters": 0}, ValueError, r"^num_iters: expected >= 1, got 0$"),
    ("uraft", {"opset": 16}, ValueError, r"^opset: expected >= 18"),
], ids=["missing_checkpoint", "not_raft", "height", "width", "num_iters", "opset"])
def test_bad_arguments_are_one_line_errors(tmp_path, checkpoint, kwargs, error, message):
    with pytest.raises(error, match=message) as raised:
        export_onnx(checkpoint_path(checkpoint, tmp_path), tmp_path / "out.onnx", **kwargs)
    assert "\n" not in str(raised.value) and not (tmp_path / "out.onnx").exists()
