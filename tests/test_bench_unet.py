"""bench/bench_unet.py: the U-Net's training and inference throughput and peak memory, on a small input."""

from .conftest import bench_script


def test_reports_training_and_inference_speed_and_memory(monkeypatch, capsys):
    run = bench_script("bench_unet", monkeypatch)
    run("--size", "32", "--batch", "2", "--steps", "2", "--threads", "1")
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "U-Net (401,940 parameters), 32×32, batch 2, 1 thread(s), 2 steps"
    assert lines[1].startswith("training s/step: median ") and float(lines[1].split("; ")[1].split()[0]) > 0
    assert lines[2].startswith("inference: ") and lines[2].endswith("ms/image)")
    before, after = (float(w) for w in lines[3].replace(" MiB", "").split() if w.replace(".", "").isdigit())
    assert after >= before > 0
