"""Registering a video to one frame: the warm start, the reference encoded once, and clear errors."""

import numpy as np
import pytest
import torch

from usflow import StreamingRegistrar, register, register_sequence
from usflow.baselines import DISRegistrar, IdentityRegistrar
from usflow.baselines.base import Registrar
from usflow.flow import warp


def _video(n=4, size=96, seed=0):
    """A smooth random texture shifted right by 0.8 px per frame: frames (n, H, W) uint8."""
    rng = np.random.default_rng(seed)
    from scipy.ndimage import gaussian_filter

    base = gaussian_filter(rng.random((size, size)), 2.0)
    base = (base - base.min()) / np.ptp(base)
    frames = [warp(base, np.tile(np.array([-0.8 * i, 0.0], np.float32), (size, size, 1))) for i in range(n)]
    return (np.stack(frames) * 255).round().astype(np.uint8)


class _Recorder(Registrar):
    """Returns flow_init + 1 px in x, and remembers every warm start it was given."""

    def __init__(self):
        super().__init__()
        self.inits = []

    def forward(self, deformed, reference, flow_init=None):
        self.inits.append(None if flow_init is None else flow_init.clone())
        base = torch.zeros((deformed.shape[0], 2, *deformed.shape[-2:])) if flow_init is None else flow_init
        return base + torch.tensor([1.0, 0.0]).view(1, 2, 1, 1)


def test_each_frame_starts_from_the_previous_flow():
    rec = _Recorder()
    flows = register_sequence(_video(4), registrar=rec)
    assert rec.inits[0] is None and all(i is not None for i in rec.inits[1:])
    np.testing.assert_allclose(flows[:, 0, 0, 0], [1, 2, 3, 4])  # each flow grew from the last one
    rec_cold = _Recorder()
    flows = register_sequence(_video(4), registrar=rec_cold, warm_start=False)
    assert all(i is None for i in rec_cold.inits) and np.allclose(flows[..., 0], 1)


class _Stepper(Registrar):
    """The zero flow from zero; from a start, the start moved ``step_px`` in x (a warm start that runs away, or
    one that follows a steady motion)."""

    def __init__(self, step_px: float):
        super().__init__()
        self.step_px = step_px

    def forward(self, deformed, reference, flow_init=None):
        zero = torch.zeros((deformed.shape[0], 2, *deformed.shape[-2:]))
        return zero if flow_init is None else flow_init + torch.tensor([self.step_px, 0.0]).view(1, 2, 1, 1)


def test_restart_when_worse_keeps_the_start_from_zero_where_the_warm_start_matches_worse():
    frames = np.repeat(_video(1), 4, axis=0)  # a still video: zero motion matches exactly
    drifting = register_sequence(frames, registrar=_Stepper(5.0))
    np.testing.assert_allclose(drifting[:, 0, 0, 0], [0, 5, 10, 15])
    kept = register_sequence(frames, registrar=_Stepper(5.0), restart_when_worse=True)
    assert np.abs(kept).max() == 0  # every warm answer matched worse than the one from zero
    moving = register_sequence(_video(4), registrar=_Stepper(-0.8), restart_when_worse=True)  # _video's motion
    np.testing.assert_allclose(moving[:, 0, 0, 0], [0, -0.8, -1.6, -2.4], atol=1e-6)  # warm answers that match better stay
    rec = _Recorder()  # frame 0 from zero, then each frame from its warm start and again from zero
    register_sequence(frames, registrar=rec, restart_when_worse=True)
    assert [i is None for i in rec.inits] == [True, False, True, False, True, False, True]  # frame 0, then warm + cold
    with pytest.raises(ValueError, match="restart_when_worse: compares a warm start with a start from zero"):
        StreamingRegistrar(DISRegistrar(), frames[0], warm_start=False, restart_when_worse=True)


def test_without_warm_start_it_equals_register_per_frame():
    frames = _video(3)
    flows = register_sequence(frames, method="dis", warm_start=False)
    for i, frame in enumerate(frames):
        np.testing.assert_array_equal(flows[i], register(frames[0], frame, method="dis"))
    inner = flows[2][16:-16, 16:-16]
    assert abs(inner[..., 0].mean() - (-1.6)) < 0.3  # frame 2 is frame 0 moved 1.6 px right: u = -1.6


def test_fixed_as_deformed_gives_the_compensating_flows():
    frames = _video(3)
    flows = register_sequence(frames, method="dis", fixed_role="deformed", warm_start=False)
    np.testing.assert_array_equal(flows[2], register(frames[2], frames[0], method="dis"))
    inner = (slice(16, -16), slice(16, -16))
    compensated = warp(frames[2] / 255.0, flows[2])
    assert np.abs(compensated - frames[0] / 255.0)[inner].mean() < 0.5 * np.abs(frames[2] / 255.0 - frames[0] / 255.0)[inner].mean()


@pytest.mark.parametrize("fixed_role", ["reference", "deformed"])
def test_raft_fixed_frame_encoded_once_gives_the_pairwise_flows(fixed_role):
    from usflow.models.raft import RAFTRegistrar

    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=2).eval()
    frames = _video(3)
    stream = StreamingRegistrar(net, frames[0], fixed_role=fixed_role, warm_start=False)
    assert stream._features is not None
    as_t = lambda f: torch.from_numpy(f / 255.0).float()[None, None]  # noqa: E731
    with torch.no_grad():
        for frame in frames[1:]:
            pair = (as_t(frame), as_t(frames[0])) if fixed_role == "reference" else (as_t(frames[0]), as_t(frame))
            expected = net(*pair)[0].permute(1, 2, 0).numpy()
            np.testing.assert_allclose(stream(frame), expected, atol=1e-4)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a GPU: a network moved there tracks there")
def test_a_network_on_a_gpu_tracks_on_it():
    from usflow.models.raft import RAFTRegistrar

    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=2).eval()
    frames = _video(3)
    on_cpu = register_sequence(frames, registrar=net)
    on_gpu = register_sequence(frames, registrar=net.cuda())
    np.testing.assert_allclose(on_gpu, on_cpu, atol=1e-3)


def test_reset_forgets_the_previous_flow():
    rec = _Recorder()
    stream = StreamingRegistrar(rec, _video(1)[0])
    stream(_video(1)[0])
    stream.reset()
    stream(_video(1)[0])
    assert rec.inits[-1] is None


def test_bad_input_is_one_line():
    frames = _video(2)
    with pytest.raises(ValueError, match="warm_start: IdentityRegistrar takes no flow_init"):
        StreamingRegistrar(IdentityRegistrar(), frames[0])
    stream = StreamingRegistrar(DISRegistrar(), frames[0])
    with pytest.raises(ValueError, match=r"frame: expected the fixed frame's shape \(96, 96\), got \(64, 64\)"):
        stream(np.zeros((64, 64), np.uint8))
    with pytest.raises(ValueError, match=r"frames: expected \(N, H, W\)"):
        register_sequence(frames[0], method="dis")
    with pytest.raises(ValueError, match=r"fixed: expected a frame index in 0..1, got 5"):
        register_sequence(frames, method="dis", fixed=5)
    with pytest.raises(ValueError, match=r"fixed_role: expected one of reference, deformed, got 'moving'"):
        register_sequence(frames, method="dis", fixed_role="moving")
    assert register_sequence(frames, method="identity").shape == (2, 96, 96, 2)  # no warm start: every frame from zero
