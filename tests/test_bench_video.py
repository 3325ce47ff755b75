"""bench/bench_video.py: the online tracking rate table."""

from pathlib import Path

import pytest

from .conftest import bench_script

WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"


def test_the_tracking_rate_table(monkeypatch, capsys):
    run = bench_script("bench_video", monkeypatch)
    run("--sizes", "64", "--frames", "3", "--threads", "1", "--iters", "1", "2", "--uraft", str(WEIGHTS))
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 64 |")]
    names = [row.split(" | ")[1] for row in rows]
    assert names == ["U-RAFT 2 it, each pair from scratch", "U-RAFT 1 it, streaming (cached features, warm)",
                     "U-RAFT 2 it, streaming (cached features, warm)", "U-RAFT ≤2 it, streaming, stop < 0.05 px",
                     "DIS (defaults), streaming (warm)"]
    assert all(float(row.split(" | ")[2]) > 0 and float(row.split(" | ")[3].rstrip(" |")) >= 0 for row in rows)
    with pytest.raises(SystemExit):
        run("--frames", "1")
    assert "expected at least 2" in capsys.readouterr().err
