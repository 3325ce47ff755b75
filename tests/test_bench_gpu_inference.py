"""bench/gpu_inference.py, prepared for a GPU: its table on the CPU at a tiny size."""

from pathlib import Path

from .conftest import bench_script

WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"


def test_the_inference_table_on_the_cpu(monkeypatch, tmp_path, capsys):
    run = bench_script("gpu_inference", monkeypatch)
    run("--device", "cpu", "--weights", str(WEIGHTS), "--size", "64", "--batches", "1", "2", "--iters", "2",
        "--locations", "2", "--repeats", "2", "--out", str(tmp_path))
    table = (tmp_path / "inference.md").read_text().splitlines()
    rows = {line.split(" | ")[0].strip("| "): line for line in table if line.startswith("| ") and "---" not in line}
    assert set(rows) == {"setting", "float32", "bf16 autocast", "bf16, channels-last"}
    assert "| +0.00 % |" in rows["float32"]
    change = float(rows["bf16 autocast"].split(" | ")[-2].rstrip(" %"))
    assert abs(change) < 5.0  # bf16 with the correlation kept in float32: close to float32's EPE
    assert "pairs/s (batch 2)" in rows["setting"] and "64² pairs, cpu" in capsys.readouterr().out
