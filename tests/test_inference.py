"""usflow.inference: a registrar prepared once (device, precision, layout), what register(device=, precision=) runs."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch

import usflow
from usflow import registration
from usflow.baselines import DISRegistrar
from usflow.inference import InferenceRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.pipeline import Pipeline

WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"


def _pair(size=128, seed=0):
    """A smooth random image and a copy shifted by (1, 2) px: deformed, reference ``(1, 1, size, size)``."""
    g = torch.Generator().manual_seed(seed)
    reference = torch.nn.functional.avg_pool2d(torch.rand(1, 1, size + 8, size + 8, generator=g), 5, 1)[..., :size, :size]
    return torch.roll(reference, shifts=(1, 2), dims=(2, 3)), reference


def test_float32_inference_is_the_network_and_leaves_the_given_registrar_as_it_was():
    net = registration.load_registrar(WEIGHTS, num_iters=3)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    deformed, reference = _pair()
    with torch.no_grad():
        expected = net(deformed, reference)
    run = InferenceRegistrar(net, channels_last=True)
    flow = run(deformed, reference)
    assert flow.dtype == torch.float32 and flow.shape == expected.shape and not flow.requires_grad
    assert (flow - expected).abs().max() < 1e-3  # only the convolutions' memory layout differs
    assert run.net is not net and next(run.net.parameters()).is_contiguous(memory_format=torch.channels_last)
    assert all(p.is_contiguous() for p in net.parameters())  # the original keeps its layout and its weights
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())
    np.testing.assert_array_equal(InferenceRegistrar(net)(deformed, reference).numpy(), expected.numpy())


def test_bf16_inference_keeps_the_correlation_in_float32_and_stays_close():
    net = registration.load_registrar(WEIGHTS, num_iters=3)
    deformed, reference = _pair(seed=1)
    full = InferenceRegistrar(net)(deformed, reference)
    run = InferenceRegistrar(net, precision="bfloat16")
    half = run(deformed, reference)
    assert all(level.dtype == torch.float32 for level in run.net.raft.corr_block.corr_pyramid)
    assert half.dtype == torch.float32 and torch.isfinite(half).all()
    assert (half - full).abs().mean() < 0.05 * full.abs().mean() + 1e-2
    warm = run(deformed, reference, flow_init=full)  # a warm start reaches the network on its device
    assert (warm - full).abs().mean() < (half - full).abs().mean() + 0.1


def test_a_pipeline_with_opencv_stages_is_prepared_as_a_copy():
    pipeline = Pipeline(stages=[RAFTRegistrar(num_iters=1), DISRegistrar()])
    twin = copy.deepcopy(pipeline.stages[1])
    assert twin is not pipeline.stages[1] and twin.config == pipeline.stages[1].config
    deformed, reference = _pair(seed=2)
    with torch.no_grad():
        expected = pipeline(deformed, reference)
    torch.testing.assert_close(InferenceRegistrar(pipeline)(deformed, reference), expected)


def test_register_runs_the_prepared_registrar_and_keeps_it_for_later_calls():
    deformed, reference = (t[0, 0].numpy() for t in _pair(seed=3))
    full = usflow.register(reference, deformed, checkpoint=str(WEIGHTS), num_iters=2)
    hits = registration._prepared.cache_info().hits
    half = usflow.register(reference, deformed, checkpoint=str(WEIGHTS), num_iters=2, precision="bfloat16")
    again = usflow.register(reference, deformed, checkpoint=str(WEIGHTS), num_iters=2, precision="bfloat16")
    assert registration._prepared.cache_info().hits == hits + 1  # the bf16 registrar was built once
    np.testing.assert_array_equal(half, again)
    assert not np.array_equal(half, full) and np.abs(half - full).mean() < 0.05 * np.abs(full).mean() + 1e-2
    batch = usflow.register_batch(reference[None], deformed[None], checkpoint=str(WEIGHTS), num_iters=2, precision="bfloat16")
    np.testing.assert_array_equal(batch[0], half)


@pytest.mark.parametrize("bad, message", [
    ({"precision": "half"}, "precision: expected one of float32, bfloat16, float16, got 'half'"),
    ({"device": "nonsense"}, "device: expected a torch device such as 'cpu' or 'cuda', got 'nonsense'"),
    ({"device": "meta"}, "device: expected 'cpu' or 'cuda', got 'meta'"),
])
def test_bad_device_or_precision_is_a_one_line_error(bad, message):
    image = np.zeros((32, 32), np.float32)
    with pytest.raises(ValueError, match=f"^{message}"):
        usflow.register(image, image, checkpoint=str(WEIGHTS), **bad)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message on a machine without a GPU")
def test_a_gpu_that_is_not_there_is_named():
    with pytest.raises(ValueError, match=r"^device: 'cuda' is not available here"):
        InferenceRegistrar(DISRegistrar(), device="cuda")
    with pytest.raises(ValueError, match="registrar: expected a usflow Registrar, got Linear"):
        InferenceRegistrar(torch.nn.Linear(1, 1))
