"""bench/known_motion_checks.py: the known-answer table of registrars on the clinical crops."""

import math

import numpy as np

import pytest
import torch

from usflow.baselines import DISRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.pipeline import Pipeline

from .conftest import bench_script, save_registrar



@pytest.fixture
def checks(monkeypatch):
    return bench_script("known_motion_checks", monkeypatch)


def test_table_of_classical_and_trained_registrars(checks, tmp_path):
    torch.manual_seed(0)
    net = save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "net.pt")
    out = tmp_path / "checks.md"
    chain = save_registrar(Pipeline(stages=[RAFTRegistrar(num_iters=1), DISRegistrar()]), tmp_path / "chain.pt")
    twin = tmp_path / "twin"
    twin.mkdir()
    twin = save_registrar(RAFTRegistrar(num_iters=1), twin / "net.pt")  # the same name as net: told apart by file
    checks(net, f"{chain}@0", str(twin), "--classical", "identity", "--out", str(out), "--figure",
           str(tmp_path / "identical.png"), "--shift-gain", "2", "--iterations", "2")
    lines = [line for line in out.read_text().splitlines() if line.startswith("| ") and "registrar" not in line]
    gains = [line for line in lines if "| lateral |" in line or "| axial |" in line]
    rows = {line.split("|")[1].strip(): [float(c) for c in line.split("|")[2:-1]] for line in lines if line not in gains}
    assert len(gains) == 8 and "| identity | lateral | 0.00 |" in gains  # 4 registrars × 2 axes
    assert set(rows) == {"identity", f"net ({net})", f"net ({twin})", "chain, stage 0 alone"}
    assert rows["identity"][:2] == [0.0, 0.0] and rows["identity"][2] > 2.0  # no motion found: the shift's whole size
    assert "3 real frames (px), each network with 2 update iterations." in out.read_text()
    assert (tmp_path / "identical.png").stat().st_size > 1000
    assert checks.module.build(str(net), 3).num_iters == 3 and checks.module.build(str(net)).num_iters == 1
    with pytest.raises(SystemExit):
        checks("--classical", "identity", "--out", str(out))  # never overwritten


def test_per_frame_rows_name_each_crop(checks, tmp_path):
    out = tmp_path / "frames.md"
    checks("--classical", "identity", "--per-frame", "--out", str(out))
    rows = [line.split("|")[1:-1] for line in out.read_text().split("Each frame (px).")[1].splitlines()
            if line.startswith("| identity |")]
    with np.load(checks.module.REAL_FRAMES) as frames:
        assert [row[1].strip() for row in rows] == list(frames.files)  # one row per crop, in the file's order
    for row in rows:  # no motion found: nothing between copies, the (+2, -1) px shift's whole size
        identical, noisy, shift = (float(c) for c in row[2:5])
        assert identical == noisy == 0.0 and shift == pytest.approx(2.236, abs=1e-3)


def test_shift_parts_translation_errors_and_upsampled_inputs(checks, tmp_path):
    out = tmp_path / "parts.md"
    checks("--classical", "identity", "farneback", "--shift-parts", "--translation-error", "1", "-3", "--input-scale", "2",
           "--out", str(out))
    text = out.read_text()
    assert "| identity | lateral | 1.000 | 3.000 |" in text and "| identity | axial | 1.000 | 3.000 |" in text
    parts = {line.split("|")[1].strip(): [float(c) for c in line.split("|")[2:-1]]
             for line in text.split("bias |median flow")[1].splitlines() if line.startswith("| ") and "registrar" not in line}
    assert "upsampled 2x" in text and set(parts) == {"identity", "farneback"}
    assert parts["identity"][:2] == [2.236, 0.0]  # no motion found: the (+2, -1) px shift's whole size, all bias
    assert math.isnan(parts["identity"][2])  # no flow to correlate
    assert parts["farneback"][0] < 0.2 and parts["farneback"][1] < 0.5  # the motion is brought back to the frames' pixels
    with pytest.raises(SystemExit):
        checks("--classical", "identity", "--input-scale", "0")
    with pytest.raises(SystemExit):
        checks("--classical", "identity", "--translation-error", "0")


def test_fluid_texture_frames_are_fixed_and_hold_an_anechoic_region(checks, monkeypatch, tmp_path):
    monkeypatch.setattr(checks.module, "FLUID_TEXTURES", (2, 64))
    first, again = checks.module.frames("fluid_textures"), checks.module.frames("fluid_textures")
    assert list(first) == ["texture_0", "texture_1"]
    assert all(frame.shape == (64, 64) and frame.dtype == np.uint8 for frame in first.values())
    assert all(np.array_equal(first[k], again[k]) for k in first)  # one fixed set, whatever ran before
    assert not np.array_equal(first["texture_0"], first["texture_1"])
    assert all((frame < 8).mean() > 0.05 for frame in first.values())  # fluid: a large share of near-black pixels
    out = tmp_path / "fluid.md"
    checks("--classical", "identity", "--frames", "fluid_textures", "--anechoic", "--out", str(out))
    text = out.read_text()
    row = next(line for line in text.split("anechoic pixels")[1].splitlines() if line.startswith("| identity"))
    share, anechoic, echoic, worst = (float(c) for c in row.split("|")[2:-1])
    assert "2 fluid_textures frames" in text and share > 0.05 and anechoic == echoic == worst == 0.0


def test_own_start_errors_are_tabled_for_registrars_that_take_a_start(checks, tmp_path):
    torch.manual_seed(0)
    net = save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "net.pt")
    out = tmp_path / "own.md"
    checks(net, "--classical", "identity", "--own-starts", "3", "--out", str(out))
    rows = [line for line in out.read_text().split("each next one from the previous pass's flow")[1].splitlines()
            if line.startswith("| ")]
    assert rows[0] == "| registrar | pass 1 | pass 2 | pass 3 |"
    (row,) = [line for line in rows if line.startswith("| net")]  # identity takes no start: no row
    assert len([float(c) for c in row.split("|")[2:-1]]) == 3
    with pytest.raises(SystemExit):
        checks(net, "--own-starts", "2", "--input-scale", "2")


def test_frame_scale_resamples_the_frames_and_keeps_the_motions_in_their_new_pixels(checks, tmp_path):
    real = checks.module.frames("real")
    half = checks.module.resampled(real, 0.5)
    assert all(half[k].shape == tuple(round(n / 2) for n in real[k].shape) and half[k].dtype == np.uint8 for k in real)
    assert checks.module.resampled(real, 1.0) is real
    out = tmp_path / "half.md"
    checks("--classical", "identity", "--frame-scale", "0.5", "--out", str(out))
    text = out.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| identity"))
    shift_error = float(row.split("|")[4])
    assert "3 real frames (px), resampled 0.5x." in text
    assert shift_error == pytest.approx(math.hypot(2, 1), abs=1e-3)  # the (+2, -1) px shift, in the halved frames' pixels
    with pytest.raises(SystemExit):
        checks("--classical", "identity", "--frame-scale", "0")
