"""RAFT's inference path: adaptive iterations, float32 correlation under autocast, and the registrar built once."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

from usflow.models.raft import RAFTRegistrar
from usflow.registration import registrar_for

WEIGHTS = Path(__file__).resolve().parents[2] / "weights" / "uraft.pt"


def _pair(size=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    reference = torch.nn.functional.avg_pool2d(torch.rand(1, 1, size + 8, size + 8, generator=g), 5, 1)[..., :size, :size]
    return torch.roll(reference, shifts=(1, 2), dims=(2, 3)), reference  # deformed, reference


@torch.no_grad()
def test_adaptive_iterations_stop_when_the_update_falls_below_the_tolerance():
    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=6).eval()
    deformed, reference = _pair()
    assert len(net.iterations(deformed, reference)) == 6
    assert len(net.with_iterations(6, stop_below_px=1e6).iterations(deformed, reference)) == 1  # any update is below
    assert len(net.with_iterations(6, stop_below_px=1e-12).iterations(deformed, reference)) == 6  # none is
    steady = net.with_iterations(6, stop_below_px=1e6)
    assert steady.config["stop_below_px"] == 1e6 and "stop_below_px" not in net.with_iterations(6).config
    with pytest.raises(ValueError, match="stop_below_px: expected a positive number"):
        RAFTRegistrar(stop_below_px=0.0)


@torch.no_grad()
def test_under_bf16_autocast_the_correlation_and_coordinates_stay_float32():
    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=3).eval()
    deformed, reference = _pair()
    full = net(deformed, reference)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        half = net(deformed, reference)
        pyramid = net.raft.corr_block.corr_pyramid
    assert all(level.dtype == torch.float32 for level in pyramid)
    assert half.dtype == torch.float32 and torch.isfinite(half).all()
    assert (half - full).abs().mean() < 0.05 * full.abs().mean() + 1e-3  # bf16 elsewhere, close to float32


def test_register_builds_a_network_once_per_file_version(tmp_path):
    weights = tmp_path / "uraft.pt"
    weights.write_bytes(WEIGHTS.read_bytes())
    first = registrar_for("uraft", str(weights))
    assert registrar_for("uraft", str(weights)) is first and not first.training
    assert registrar_for("uraft", str(weights), 4) is not first
    stat = weights.stat()
    os.utime(weights, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))  # the file retrained: read again
    assert registrar_for("uraft", str(weights)) is not first


def test_register_stops_adaptively_within_its_iteration_count(tmp_path):
    import numpy as np

    import usflow

    deformed, reference = (t[0, 0].numpy() for t in _pair(size=96, seed=1))
    full = usflow.register(reference, deformed, method="uraft", checkpoint=str(WEIGHTS), num_iters=8)
    early = usflow.register(reference, deformed, method="uraft", checkpoint=str(WEIGHTS), num_iters=8, stop_below_px=1e6)
    one = usflow.register(reference, deformed, method="uraft", checkpoint=str(WEIGHTS), num_iters=1)
    np.testing.assert_array_equal(early, one)  # stopped after the first update
    assert not np.array_equal(full, one)
    assert registrar_for("uraft", str(WEIGHTS), 8, 1e6).stop_below_px == 1e6
    with pytest.raises(ValueError, match="num_iters, stop_below_px: apply to method='uraft'"):
        usflow.register(reference, deformed, method="dis", stop_below_px=0.1)
