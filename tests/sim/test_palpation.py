"""Ground truth and tissue behaviour on a 256 px palpation sequence, monotonic 2 → 22 N."""

import numpy as np
import pytest

from usflow.eval.metrics import zncc
from usflow.flow import jacobian_determinant, warp
from usflow.sim import PhantomConfig, simulate_palpation

VEIN, ARTERY = 1, 2


@pytest.fixture(scope="module")
def seq():
    return simulate_palpation(3, PhantomConfig(image_size=256), n_frames=21)


def _forces(seq):
    return np.array([f.force_n for f in seq.frames])


def _frame_near(seq, force):
    return seq.frames[int(np.argmin(np.abs(_forces(seq) - force)))]


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def _area(frame, label):
    return int((frame.mask == label).sum())


def test_sequence_layout(seq):
    forces = _forces(seq)
    assert seq.kind == "palpation" and len(seq.frames) == 21
    assert forces[0] == pytest.approx(2.0) and forces[-1] == pytest.approx(22.0)
    assert np.all(np.diff(forces) > 0)
    assert np.all(seq.frames[0].flow == 0)
    f = seq.frames[5]
    assert f.image.shape == (256, 256) and f.image.dtype == np.uint8
    assert f.mask.dtype == np.uint8 and set(np.unique(f.mask)) == {0, VEIN, ARTERY}
    assert f.flow.shape == (256, 256, 2) and f.flow.dtype == np.float32
    assert f.time_s == pytest.approx(0.5)


@pytest.mark.parametrize("force, min_iou", [(10.0, 0.9), (22.0, 0.8)])
def test_gt_flow_carries_the_vein_mask(seq, force, min_iou):
    frame = _frame_near(seq, force)
    warped = warp(seq.frames[0].mask, frame.flow, mode="nearest")
    assert _iou(warped == VEIN, frame.mask == VEIN) >= min_iou
    assert _iou(warped == ARTERY, frame.mask == ARTERY) >= min_iou


def test_gt_flow_registers_the_speckle(seq):
    frame = _frame_near(seq, 10.0)
    ref = seq.frames[0]
    inside = frame.inside_reference
    registered = zncc(warp(ref.image, frame.flow), frame.image, inside)
    unregistered = zncc(ref.image, frame.image, inside)
    assert registered > 0.5
    assert registered > unregistered + 0.3


def test_vein_collapses_artery_keeps_its_area(seq):
    first, last = seq.frames[0], seq.frames[-1]
    assert _area(last, VEIN) < 0.5 * _area(first, VEIN)
    assert _area(last, ARTERY) > 0.8 * _area(first, ARTERY)
    vein_areas = [_area(f, VEIN) for f in seq.frames]
    assert all(b <= a * 1.01 for a, b in zip(vein_areas, vein_areas[1:]))  # progressive collapse


def test_vein_flattens_and_widens_slightly(seq):
    def extent(frame):
        rows, cols = np.nonzero(frame.mask == VEIN)
        return np.ptp(rows) + 1, np.ptp(cols) + 1

    (h0, w0), (h1, w1) = extent(seq.frames[0]), extent(seq.frames[-1])
    assert h1 < 0.5 * h0
    assert w0 < w1 < 1.4 * w0


def test_displacement_grows_sublinearly_with_force(seq):
    mean_disp = {force: np.linalg.norm(_frame_near(seq, force).flow, axis=-1).mean() for force in (12.0, 22.0)}
    assert mean_disp[12.0] > 5.0  # pixels: a real compression
    assert mean_disp[12.0] < mean_disp[22.0] < 1.8 * mean_disp[12.0]  # ΔF doubles, displacement does not


@pytest.fixture(scope="module")
def untilted():
    return simulate_palpation(3, PhantomConfig(tilt_deg=(0.0, 0.0)), n_frames=3)


def test_tissue_moves_toward_probe_and_bulges_sideways(untilted):
    flow = untilted.frames[-1].flow
    # tissue seen at depth came from deeper in the reference (it moved up, toward the probe),
    # more so the deeper it is
    dy_by_row = flow[..., 1].mean(axis=1)
    assert dy_by_row[200] > dy_by_row[100] > dy_by_row[20] > 0
    # near-incompressible: tissue at the image sides came from nearer the probe axis
    assert flow[100:200, -10:, 0].mean() < -0.5 and flow[100:200, :10, 0].mean() > 0.5


def test_gt_flow_never_folds(seq):
    for frame in seq.frames[1:]:
        assert jacobian_determinant(frame.flow).min() > 0.0


def test_a_tilted_probe_drags_the_tissue_sideways():
    """A tilted probe's tangential traction (friction-limited) shears the tissue: the lateral ground truth
    grows with depth and its sign follows the tilt."""
    lateral = {}
    for tilt in (-8.0, 8.0):
        config = PhantomConfig(tilt_deg=(tilt, tilt), friction=(0.3, 0.3))
        flow = simulate_palpation(3, config, n_frames=3).frames[-1].flow
        lateral[tilt] = flow[..., 0].mean(axis=1)  # (H,) mean dx per row
    for tilt, sign in ((-8.0, -1.0), (8.0, 1.0)):
        assert sign * (lateral[tilt][200] - lateral[tilt][20]) > 3.0  # px, deep tissue lags behind the skin
    assert lateral[8.0][150] - lateral[-8.0][150] > 5.0


def test_tissue_from_below_points_outside_the_reference(untilted):
    inside = untilted.frames[-1].inside_reference
    assert inside[:100].all()
    assert not inside[-5:].any()  # pushed up from below the reference image
