"""bench/teacher_masks.py: how good a teacher's labels are where its forward-backward mask keeps them."""

import math

import pytest
import torch

from usflow.baselines import IdentityRegistrar
from usflow.data.datasets import ForcePairDataset, PairSpec
from usflow.data.format import read_dataset

from .conftest import bench_script, save_registrar


@pytest.fixture
def masks(monkeypatch):
    return bench_script("teacher_masks", monkeypatch)


def test_zero_flow_is_kept_everywhere_and_misses_by_the_whole_motion(masks, tiny_dataset):
    pairs = ForcePairDataset(read_dataset(tiny_dataset).split("train"), PairSpec(2.0, 10.0))
    q = masks.module.mask_quality(IdentityRegistrar(), pairs)
    motion = torch.cat([torch.linalg.vector_norm(pairs[i]["flow"], dim=0).flatten() for i in range(len(pairs))])
    assert q["kept_share"] == 1.0 and math.isnan(q["epe_dropped_px"])  # zero flow undoes itself: nothing dropped
    assert q["epe_kept_px"] == pytest.approx(float(motion.mean()), rel=1e-5) and q["epe_kept_px"] > 0.1


def test_the_table_has_one_row_per_teacher(masks, tiny_dataset, tmp_path, capsys):
    zero = save_registrar(IdentityRegistrar(), tmp_path / "zero.pt")
    masks("--teacher", "recipe", zero, "--pairs", "2", "--force", "10", "--threads", "1", f"data.root={tiny_dataset}")
    rows = [line.split("|")[1:-1] for line in capsys.readouterr().out.splitlines() if line.startswith(f"| {zero}")
            or line.startswith("| recipe")]
    assert [r[0].strip() for r in rows] == ["recipe", zero]
    assert all(0.0 <= float(r[1]) <= 1.0 for r in rows) and float(rows[1][1]) == 1.0


def test_a_missing_teacher_file_is_one_line(masks, tmp_path):
    with pytest.raises(SystemExit):
        masks("--teacher", str(tmp_path / "none.pt"))
