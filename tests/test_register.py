"""usflow.register: every classical method recovers a known smooth deformation; clear errors."""

from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from usflow import register, register_batch, warp
from usflow.flow import flow_to_torch

from .conftest import smooth_field


@pytest.fixture(scope="module")
def pair():
    rng = np.random.default_rng(7)
    ref = gaussian_filter(rng.random((96, 96)), 1.5)
    ref = ((ref - ref.min()) / np.ptp(ref)).astype(np.float32)
    gt = smooth_field(96, rng, amplitude=3.0)
    return ref, warp(ref, gt), gt


@pytest.mark.parametrize("method", ["farneback", "dis", "demons"])
def test_classical_methods_beat_identity(pair, method):
    ref, deformed, gt = pair
    inner = (slice(8, -8), slice(8, -8))
    err = lambda f: np.linalg.norm(f - gt, axis=-1)[inner].mean()  # noqa: E731
    flow = register(ref, deformed, method=method)
    assert flow.shape == (96, 96, 2) and flow.dtype == np.float32
    assert err(flow) < 0.3 * err(register(ref, deformed, method="identity"))


def test_uint8_and_float_inputs_agree(pair):
    ref, deformed, _ = pair
    as_u8 = lambda a: np.rint(a * 255).astype(np.uint8)  # noqa: E731
    np.testing.assert_allclose(
        register(as_u8(ref), as_u8(deformed), method="dis"), register(ref, deformed, method="dis"), atol=1e-3
    )


def test_batch_form(pair):
    ref, deformed, _ = pair
    flows = register_batch(np.stack([ref, ref]), np.stack([deformed, ref]), method="farneback")
    assert flows.shape == (2, 96, 96, 2) and np.abs(flows[1]).max() < 0.1


def test_bad_inputs(pair):
    ref, deformed, _ = pair
    with pytest.raises(ValueError, match="shapes differ"):
        register(ref, deformed[:64], method="dis")
    with pytest.raises(ValueError, match="2-D grayscale"):
        register(np.stack([ref] * 3, -1), np.stack([deformed] * 3, -1), method="dis")
    with pytest.raises(ValueError, match=r"within \[0, 1\]"):
        register(ref * 255, deformed * 255, method="dis")
    with pytest.raises(ValueError, match="uint8 or float"):
        register(ref.astype(np.int32), deformed.astype(np.int32), method="dis")
    with pytest.raises(ValueError, match="method: expected one of"):
        register(ref, deformed, method="voxelmorph")
    with pytest.raises(ValueError, match="needs a trained checkpoint"):
        register(ref, deformed, method="uraft")
    with pytest.raises(FileNotFoundError, match="checkpoint=.*no such file"):
        register(ref, deformed, method="uraft", checkpoint="/nonexistent.ckpt")
    with pytest.raises(ValueError, match="method='identity' takes no warm start"):
        register(ref, deformed, method="identity", flow_init=np.zeros((96, 96, 2), np.float32))
    with pytest.raises(ValueError, match=r"flow_init: expected shape \(1, 96, 96, 2\)"):
        register(ref, deformed, method="dis", flow_init=np.zeros((96, 94, 2), np.float32))


@pytest.mark.parametrize("method", ["farneback", "dis", "demons"])
def test_classical_warm_start_is_refined(pair, method):
    """A warm start near the truth beats none on a large displacement, and the method still refines it."""
    ref, _, gt = pair
    big = gt + np.array([9.0, -7.0], np.float32)  # a shift beyond a coarse-to-fine method's easy reach
    deformed = warp(ref, big)
    inner = (slice(20, -20), slice(20, -20))
    err = lambda f: np.linalg.norm(f - big, axis=-1)[inner].mean()  # noqa: E731
    start = gaussian_filter(big, (6, 6, 0)) + 0.7  # smooth and off by 1 px: something left to refine
    warm = register(ref, deformed, method=method, flow_init=start)
    assert err(warm) < err(register(ref, deformed, method=method))
    assert err(warm) < 0.8 * err(start)


SHIPPED_PIPELINE = Path(__file__).resolve().parents[1] / "weights" / "uraft_dis_vr_chain.pt"


@pytest.fixture(scope="module")
def phantom_compression():
    """A 2 N → 10 N compression at a phantom location in none of the default dataset's splits."""
    from usflow.sim import PhantomScene

    scene = PhantomScene(seed=987)
    reference, deformed = scene.render(2.0), scene.render(10.0)
    return reference, deformed


def test_shipped_pipeline_registers_a_new_phantom_location(phantom_compression):
    """The pipeline uraft+dis+vr (weights/, docs/registration.md) on an unseen anatomy, against the exact
    ground truth: far better than identity, better than DIS (which it runs inside), and its vessel overlap at
    least DIS's."""
    import torch

    from usflow.eval.metrics import vessel_iou

    reference, deformed = phantom_compression
    inside = deformed.inside_reference
    err = lambda f: float(np.linalg.norm(f - deformed.flow, axis=-1)[inside].mean())  # noqa: E731
    flows = {m: register(reference.image, deformed.image, method=m) for m in ("identity", "dis")}
    flows["chain"] = register(reference.image, deformed.image, method="pipeline", checkpoint=str(SHIPPED_PIPELINE))
    assert err(flows["chain"]) < 0.3 * err(flows["identity"])
    assert err(flows["chain"]) < 0.75 * err(flows["dis"])
    masks = [torch.from_numpy(m.astype(np.int64))[None] for m in (reference.mask, deformed.mask)]
    iou = {m: float(vessel_iou(*masks, flow_to_torch(f)[None])[0]) for m, f in flows.items()}
    assert iou["chain"] >= iou["dis"] - 0.01


def test_uraft_is_the_network_alone(pair, tmp_path, monkeypatch):
    """method="uraft" runs one RAFT pass and no classical code; a pipeline file needs method="pipeline"."""
    import cv2
    import torch

    from usflow.models.raft import RAFTRegistrar
    from usflow.pipeline import Pipeline
    from usflow.baselines import DISRegistrar

    from .conftest import save_registrar

    ref, deformed, _ = pair
    torch.manual_seed(0)
    network = save_registrar(RAFTRegistrar(num_iters=2), tmp_path / "net.pt")
    chain = save_registrar(Pipeline(stages=[DISRegistrar(), RAFTRegistrar(num_iters=1)]), tmp_path / "chain.pt")

    def no_classical(*args, **kwargs):
        raise AssertionError("classical code ran")

    monkeypatch.setattr(cv2, "DISOpticalFlow_create", no_classical)
    monkeypatch.setattr(cv2, "calcOpticalFlowFarneback", no_classical)
    monkeypatch.setattr(cv2, "VariationalRefinement_create", no_classical)
    flow = register(ref, deformed, method="uraft", checkpoint=network)
    assert flow.shape == (96, 96, 2) and np.isfinite(flow).all()
    with pytest.raises(AssertionError, match="classical code ran"):
        register(ref, deformed, method="pipeline", checkpoint=chain)  # the patch does catch a DIS stage
    with pytest.raises(ValueError, match="holds a Pipeline, not the RAFTRegistrar network alone of method=.uraft.; use method=.pipeline."):
        register(ref, deformed, method="uraft", checkpoint=chain)
    with pytest.raises(ValueError, match="num_iters, stop_below_px: apply to method='uraft'"):
        register(ref, deformed, method="pipeline", checkpoint=chain, num_iters=4)


def test_register_uses_the_trained_iteration_count(pair, tmp_path):
    import torch

    from usflow.models.raft import RAFTRegistrar
    from usflow.registration import registrar_for

    from .conftest import save_registrar

    torch.manual_seed(0)
    path = save_registrar(RAFTRegistrar(num_iters=3), tmp_path / "net.pt")
    assert registrar_for("uraft", path, None).num_iters == 3
    assert registrar_for("uraft", path, 7).num_iters == 7
    ref, deformed, _ = pair
    np.testing.assert_array_equal(register(ref, deformed, checkpoint=path), register(ref, deformed, checkpoint=path, num_iters=3))


def test_flownet_method_runs_the_flownet_alone(pair, tmp_path):
    import torch

    from usflow.models.flownet import FlowNetRegistrar
    from usflow.models.raft import RAFTRegistrar

    from .conftest import save_registrar

    ref, deformed, _ = pair
    torch.manual_seed(0)
    flownet = save_registrar(FlowNetRegistrar(), tmp_path / "flownet.pt")
    flow = register(ref, deformed, method="flownet", checkpoint=flownet)
    assert flow.shape == (96, 96, 2) and np.abs(flow).max() < 0.1  # untrained: near-zero flow
    raft = save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "raft.pt")
    with pytest.raises(ValueError, match="holds a RAFTRegistrar, not the FlowNetRegistrar network alone of method='flownet'"):
        register(ref, deformed, method="flownet", checkpoint=raft)
