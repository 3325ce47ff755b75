"""bench/bench_onnx.py: U-RAFT's time per pair in torch and in onnxruntime, on a small pair."""

import pytest

from .conftest import bench_script


def test_times_torch_and_onnxruntime_per_pair(monkeypatch, capsys, tmp_path):
    run = bench_script("bench_onnx", monkeypatch)
    run("--size", "64", "--iters", "1", "--repeats", "2", "--threads", "1")
    lines = capsys.readouterr().out.splitlines()
    header, difference = lines[0].split("; max |ONNX - torch| ")
    assert header.startswith("uraft.pt, 1 iterations, 64x64 pair, 1 thread(s), 2 repeats; export ")
    assert float(difference.removesuffix(" px")) < 1e-3
    assert lines[1:3] == ["| runtime | ms/pair (median) | fastest ms | × torch |", "|---|---|---|---|"]
    torch_row, onnx_row = (line.strip("|").split(" | ") for line in lines[3:])
    assert torch_row[0].strip() == "torch" and torch_row[3].strip() == "1.00"
    assert onnx_row[0].strip() == "onnxruntime" and float(onnx_row[1]) > 0 and float(onnx_row[3]) > 0
    with pytest.raises(SystemExit):
        run(str(tmp_path / "missing.pt"))
    assert "missing.pt: no such file" in capsys.readouterr().err
