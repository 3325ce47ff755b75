import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usflow.robot.contact import ContactModel
from usflow.robot.frames import probe_orientation, transform
from usflow.robot.imaging import CouplingModel, ScanImager

from .conftest import cylinder, exact_trajectory, flat

COUPLING = CouplingModel(full_contact_depth_m=0.001)


def _pose(surface, depth, tilt=np.zeros(3), uv=np.zeros(2)):
    n = surface.normal(uv)
    rot = probe_orientation(n, np.array([0.0, 1.0, 0.0])) * Rotation.from_rotvec(tilt)
    return transform(rot, surface.point(uv) - depth * n)


@pytest.fixture(scope="module")
def scene():
    sim = pytest.importorskip("usflow.sim", reason="the phantom simulator (usflow.sim) is not available")
    return sim.PhantomScene(0, sim.PhantomConfig(image_size=64))


def test_coupling_needs_pressure_and_alignment():
    surface = flat()
    np.testing.assert_allclose(COUPLING.columns(surface, _pose(surface, 0.004), 64), 1.0)
    np.testing.assert_allclose(COUPLING.columns(surface, _pose(surface, -0.001), 64), 0.0)
    tilted = COUPLING.columns(surface, _pose(surface, 0.002, tilt=np.array([0, 0, np.deg2rad(6)])), 64)
    assert tilted[0] < 0.5 < tilted[-1] or tilted[-1] < 0.5 < tilted[0]  # one edge lifts off
    assert np.all(np.diff(tilted) * np.sign(tilted[-1] - tilted[0]) >= 0)
    # a convex surface under the flat face: the edges couple less than the centre
    c = cylinder()
    curved = COUPLING.columns(c, _pose(c, 0.0025), 64)
    assert curved[32] > curved[0] and curved[32] > curved[-1]


def test_degrade_darkens_uncoupled_columns(rng):
    image = np.full((16, 8), 0.6)
    out = COUPLING.degrade(image, np.r_[np.ones(4), np.zeros(4)], rng)
    np.testing.assert_allclose(out[:, :4], 0.6)
    assert out[:, 4:].mean() == pytest.approx(COUPLING.dropout_level, rel=0.3)


def test_scan_imager_scores_coupling_loss_lower(scene):
    surface = flat()
    traj = exact_trajectory(surface)
    imager = ScanImager(scene=scene, surface=surface, contact=ContactModel(), coupling=COUPLING, rate_hz=10.0)
    t = np.arange(0, 0.5, 0.002)
    good = _pose(surface, 0.004, uv=traj.positions[2, :2] - surface.origin[:2])
    positions = np.repeat(good[None, :3, 3], len(t), axis=0)
    rotations = np.repeat(good[None, :3, :3], len(t), axis=0)
    coupled = imager(t, positions, rotations, traj)
    assert coupled.zncc.size == 5 and coupled.coupling.min() == pytest.approx(1.0)
    assert coupled.zncc.mean() > 0.9  # 8 N, fully coupled: only the scanner's own noise differs
    lifted = imager(t, positions + 0.003 * good[:3, 1], rotations, traj)  # 1 mm deep: 2 N, tissue less compressed
    assert lifted.force_n[0] == pytest.approx(2.0, rel=1e-3)
    assert lifted.zncc.mean() < coupled.zncc.mean() - 0.2
    assert set(coupled.examples) == {"worst", "worst_reference", "best", "best_reference"}
