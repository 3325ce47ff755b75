"""bench/bench_pareto.py: every method side by side, the table, the CSV and the EPE-time figure."""

import csv
from pathlib import Path

import pytest

from .conftest import bench_script

WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"


def test_the_side_by_side_benchmark_writes_its_table_csv_and_figure(monkeypatch, tmp_path, capsys):
    run = bench_script("bench_pareto", monkeypatch)
    out = tmp_path / "pareto"
    run("--sizes", "64", "--locations", "2", "--threads", "1", "--iters", "1", "2", "--skip", "demons",
        "--pipeline", "", "--uraft", str(WEIGHTS), "--large-iters", "1", "--out", str(out))
    with open(out / "pareto.csv") as fh:
        rows = list(csv.DictReader(fh))
    names = [r["method"] for r in rows]
    assert names == ["identity", "farneback", "dis", "uraft (1 it)", "uraft (1 it, warm)", "uraft (2 it)",
                     "uraft (2 it, warm)", "uraft (≤2 it, warm, stop < 0.05 px)", "raft_large, untrained (1 it, timing only)"]
    by_name = {r["method"]: r for r in rows}
    assert float(by_name["dis"]["x_dis"]) == 1.0 and all(float(r["ms_per_pair"]) > 0 for r in rows)
    assert float(by_name["identity"]["epe_px"]) > float(by_name["dis"]["epe_px"])  # registration beats no motion
    assert by_name["uraft (1 it, warm)"]["warm_start"] == "True"
    per_location = [float(e) for e in by_name["dis"]["epe_per_location_px"].split()]  # what the mean ± std hides
    assert len(per_location) == 2 and abs(sum(per_location) / 2 - float(by_name["dis"]["epe_px"])) < 0.01
    large = by_name["raft_large, untrained (1 it, timing only)"]
    assert large["epe_px"] == "nan" and float(large["ms_per_pair"]) > float(by_name["uraft (1 it)"]["ms_per_pair"])
    text = (out / "pareto.md").read_text()
    assert "| timing only |" in text
    assert "GFLOP per pair" in text and "% of it" in text
    by_part = dict(part.rsplit(" ", 1) for part in text.split("GFLOP by part: ")[1].splitlines()[0].split(", "))
    assert set(by_part) == {"feature encoder", "context encoder", "update block", "of which the ConvGRU"}
    assert 0 < float(by_part["of which the ConvGRU"]) < float(by_part["update block"])
    assert (out / "registration_pareto.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(SystemExit):
        run("--skip", "dis", "--out", str(tmp_path / "x"))
    assert "DIS is the yardstick" in capsys.readouterr().err
