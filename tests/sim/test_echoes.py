"""The one-pass echo kernels equal the step-by-step physics they fuse: PSF convolution, and scatterer motion,
elevational weighting and splatting."""

import numpy as np
from scipy.ndimage import correlate1d

from usflow.sim import PhantomConfig, PhantomScene
from usflow.sim.bmode import BModeImager

CONFIG = PhantomConfig(image_size=64)


def test_psf_convolution_equals_separable_direct_convolution():
    imager = BModeImager(CONFIG)
    pad, n = imager.psf.pad, CONFIG.image_size
    rng = np.random.default_rng(0)
    grid = rng.standard_normal(imager.empty_grid().shape).astype(np.float32)
    padded = grid.view(np.complex64).astype(np.complex128)
    axial = correlate1d(padded.real, imager.psf.axial, axis=0) + 1j * correlate1d(padded.imag, imager.psf.axial, axis=0)
    expected = np.empty((n, n), dtype=np.complex128)
    q = imager.psf.lateral.shape[1] // 2
    for r in range(n):
        row = axial[r + pad]
        expected[r] = [np.dot(imager.psf.lateral[r], row[c + pad - q : c + pad + q + 1]) for c in range(n)]
    np.testing.assert_allclose(imager.convolve(grid), expected, rtol=0, atol=1e-4 * np.abs(expected).max())


def test_echo_equals_moving_weighting_and_beamforming_step_by_step():
    scene = PhantomScene(3, CONFIG)
    force, elevation = 14.0, 0.05
    echo = scene.echo(force, elevation_mm=elevation)
    phi = scene.deformation(force)
    sx, sy, sz, amp = scene.scatterers_in_view(force)
    xi, y = phi.probe_relative(sx, sy)
    x_image, y_image = phi.compression.forward(xi, y)
    loc = scene.location
    moved = sz * (1.0 + (1.0 - loc.lateral_bulge) * phi.compression.strain_at(xi, y))
    moved -= loc.elevation_drift_mm_per_n * force + elevation
    weight = np.where(np.isnan(sz), 1.0, np.exp(-0.5 * (moved / CONFIG.elevation_sigma_mm) ** 2))
    expected = scene.imager.beamform(x_image, y_image, amp * weight.astype(np.float32))
    assert np.isnan(sz).any() and (weight < 0.5).any()  # both kinds of scatterer, and the beam matters
    np.testing.assert_allclose(echo, expected, rtol=0, atol=1e-5 * np.abs(expected).max())
    assert np.abs(echo - scene.echo(force, elevation_mm=-elevation)).max() > 1e-2 * np.abs(echo).max()
