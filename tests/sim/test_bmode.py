"""B-mode physics: PSF, fully developed speckle, anechoic lumens, acoustic shadow, speckle that moves."""

import numpy as np
import pytest

from usflow.eval.metrics import zncc
from usflow.sim import PhantomConfig, PhantomScene
from usflow.sim.bmode import BModeImager
from usflow.sim.psf import FWHM, axial_sigma_mm, lateral_sigma_mm, resolution_cell_mm2
from usflow.sim.tissue import TissueType

CONFIG = PhantomConfig()
RAYLEIGH_SNR = 1.0 / np.sqrt(4.0 / np.pi - 1.0)  # 1.913


def _homogeneous_envelope(scatterers_per_cell: float, seed: int = 0) -> np.ndarray:
    """Envelope (no attenuation, no noise) of a uniform field of equal-strength scatterers."""
    rng = np.random.default_rng(seed)
    density = scatterers_per_cell / resolution_cell_mm2(CONFIG)
    n = rng.poisson(density * 44.0 * 44.0)
    x, y = rng.uniform(-22, 22, n), rng.uniform(-2, 42, n)
    amp = np.full(n, 1.0 / np.sqrt(density * CONFIG.pixel_spacing_mm**2), dtype=np.float32)
    return np.abs(BModeImager(CONFIG).beamform(x, y, amp))[16:-16, 16:-16]


def test_psf_matches_the_scanner():
    assert FWHM * axial_sigma_mm(CONFIG) == pytest.approx(0.38, abs=0.01)  # axial resolution 0.2-0.4 mm
    lateral = FWHM * lateral_sigma_mm(np.array([0.0, 20.0, 40.0]), CONFIG)
    assert lateral[1] == pytest.approx(0.7) and lateral[0] == pytest.approx(lateral[2])
    assert 0.8 < lateral[0] < 0.9  # narrowest at the focus, 20 % wider at the edges of the depth range


def test_muscle_speckle_is_fully_developed():
    envelope = _homogeneous_envelope(CONFIG.muscle_echo.scatterers_per_cell)
    assert envelope.mean() / envelope.std() == pytest.approx(RAYLEIGH_SNR, abs=0.07)
    assert (envelope**2).mean() == pytest.approx(1.0, abs=0.05)  # calibrated: muscle intensity 1


def test_tgc_compensates_most_of_the_attenuation():
    imager = BModeImager(CONFIG)
    n = CONFIG.image_size
    iq = np.ones((n, n), dtype=np.complex64)  # unit echo at every depth
    silent = np.zeros((2, n, n), dtype=np.float32)

    def intensity_by_depth(tissue):
        labels = np.full((n, n), TissueType.MUSCLE, dtype=np.uint8)
        labels[60:120] = tissue  # a 9 mm band of another tissue
        return (imager.bmode(iq, labels, silent)[1] ** 2).mean(axis=1)

    muscle = intensity_by_depth(TissueType.MUSCLE)
    # muscle 0.55 dB/cm/MHz, TGC for 0.5: -0.05 * 5 * 2 * 4 cm = -2 dB at the bottom
    assert muscle[-1] / muscle[0] == pytest.approx(10 ** (-0.2), rel=0.05)
    blood = intensity_by_depth(TissueType.VEIN)
    assert blood[-1] > 2.0 * muscle[-1]  # posterior enhancement below a fluid-filled band
    bone = intensity_by_depth(TissueType.BONE)
    assert bone[-1] < 1e-6 * muscle[-1]  # acoustic shadow


def test_sparse_scatterers_give_spiky_speckle():
    sparse = _homogeneous_envelope(1.0)
    assert sparse.mean() / sparse.std() < RAYLEIGH_SNR - 0.3


@pytest.fixture(scope="module")
def bone_scene():
    scene = PhantomScene(1)  # this location has the femur under the vessels
    assert scene.anatomy.bone is not None
    return scene


def _labels(scene, force):
    centres = (np.arange(CONFIG.image_size) + 0.5) * CONFIG.pixel_spacing_mm
    px, py = np.meshgrid(centres - CONFIG.field_of_view_mm / 2, centres)
    bx, by = scene.deformation(force).inverse(px.ravel(), py.ravel())
    return scene.anatomy.labels(bx, by).reshape(px.shape)


def test_lumens_are_dark_and_walls_bright(bone_scene):
    frame = bone_scene.render(2.0)
    labels = _labels(bone_scene, 2.0)
    image = frame.image.astype(float)
    muscle = image[labels == TissueType.MUSCLE].mean()
    assert image[frame.mask == 1].mean() < 0.3 * muscle
    assert image[frame.mask == 2].mean() < 0.3 * muscle
    assert image[labels == TissueType.WALL].mean() > 1.3 * muscle


def test_bone_casts_an_acoustic_shadow(bone_scene):
    frame = bone_scene.render(8.0)
    labels = _labels(bone_scene, 8.0)
    rows = np.arange(CONFIG.image_size)[:, None]
    top = np.where((labels == TissueType.BONE).any(axis=0), np.argmax(labels == TissueType.BONE, axis=0), 10**6)
    shadow = rows > top + 10  # 1.5 mm below the bone surface
    image = frame.image.astype(float)
    assert shadow.sum() > 1000
    assert image[shadow].mean() < 0.3 * image[labels == TissueType.MUSCLE].mean()


def test_speckle_moves_with_the_tissue():
    scene = PhantomScene(2)
    shift = 12  # pixels (1.9 mm)
    a = scene.render(8.0, 0.0).image.astype(float)
    b = scene.render(8.0, shift * CONFIG.pixel_spacing_mm).image.astype(float)

    # moving the probe right moves the tissue left in the image: the speckle follows it (it is not a
    # texture fixed to the image grid) and stays correlated
    follows = zncc(a[:, shift:], b[:, :-shift])
    assert follows > 0.8
    assert follows > zncc(a[:, shift:], b[:, shift:]) + 0.25
