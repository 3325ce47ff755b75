"""bench/bench_register.py: time per pair against DIS in the same run."""

import pytest
import torch

from usflow.models.raft import RAFTRegistrar

from .conftest import bench_script, save_registrar


def test_times_each_registrar_against_dis(monkeypatch, tmp_path, capsys):
    run = bench_script("bench_register", monkeypatch)
    torch.manual_seed(0)
    net = save_registrar(RAFTRegistrar(num_iters=2), tmp_path / "uraft.pt")
    run(net, "--size", "128", "--repeats", "2", "--threads", "1", "--iters", "1")
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "128x128 pair, 1 thread(s), 2 repeats"
    assert lines[1].startswith("  dis_by_epe: median") and lines[1].endswith("1.00x DIS")
    assert lines[2].startswith("  uraft.pt: median") and float(lines[2].split(", ")[-1].split("x")[0]) > 0
    assert lines[3].startswith("  uraft.pt (1 iterations): median")
    with pytest.raises(SystemExit):
        run(str(tmp_path / "missing.pt"))
    assert "missing.pt: no such file" in capsys.readouterr().err
