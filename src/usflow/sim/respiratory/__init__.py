"""Lung ultrasound video under a static linear probe, with respiratory motion and exact ground truth.

One seed draws a view, an anatomy, a motion field and a breathing schedule; the scatterers are generated once
and moved analytically in every frame, which :class:`~usflow.sim.bmode.BModeImager` beamforms (PSF, attenuation
along the beams, electronic noise, TGC, log compression, all as for the phantom).

Anatomy, in body coordinates ``(X, Y)`` (mm, ``X`` lateral from the probe centre, ``Y`` depth below the skin):
skin, subcutaneous fat and chest-wall muscle (with the dermis line, the fat / muscle fascia and an optional
intermuscular fascia as specular lines) above an interface ``Y_p(X) = d + s·X + ((X − c)² − c²) / 2R``:

* ``view="lung"``: the pleural line (a weak parietal line on the chest-wall side, a bright rough visceral line
  on the lung side) over aerated lung, which shows no tissue; A-lines, reverberations between the probe face
  and the pleura, at ``k`` times its depth in every column (``k = 2, 3, …``), fading by a fixed number of dB per
  order, and a faint subpleural haze, both fixed in the probe frame; 1-2 ribs, ellipses in the muscle just
  above the pleura, with a bright upper surface and an acoustic shadow (bone attenuation along the beam);
* ``view="subcostal"``: a bright domed diaphragm line over liver speckle with 0-2 anechoic vessels, 0-1 rib.

Motion (``b(t)``: breathing level, 0 at end-expiration, one ``sin^(2n)`` bump per breath):

* chest wall ``φ_t(X, Y) = (X, Y) + b(t) · h(Y) · (a_x m_x(X), a_y m_y(X))`` with ``h(Y) = q / (1 + q)``,
  ``q = (Y / L)²``, and smooth lateral modulations ``m(X) = 1 + Σ c_j T_j(X / W)`` (Chebyshev polynomials): the
  probe holds the skin, the wall is pushed against it more with depth (``a_y < 0``, toward the probe), with
  some lateral (craniocaudal) motion;
* below the interface, the lung or liver slides along it by ``σ(t) = S · b(t)``,
  ``Σ_σ(X, Y) = (X + σ, Y + Y_p(X + σ) − Y_p(X))``, then moves with the wall: ``φ_t ∘ Σ_σ(t)``. The sliding
  keeps the interface on itself (no gap, no overlap) and ``Σ_a ∘ Σ_b = Σ_{a+b}``;
* out of plane, each diffuse scatterer moves by ``e(t) = drift(t) + E · b(t) · h(Y)`` and is weighted by the
  elevational beam ``exp(−(z − e)² / 2σ_e²)``, so speckle decorrelates; specular lines extend in elevation.

Ground truth of frame ``i`` at pixel ``x``: ``P = φ_i⁻¹(x)`` by fixed-point iteration; a chest-wall pixel
(``P_Y < Y_p(P_X)``) has ``u = φ_0(P) − x``, a liver pixel ``u = φ_0(Σ_{σ_0 − σ_i}(P)) − x`` (pixels). It is
NaN below the pleura in the lung view, in and below ribs (the shadow), where the source lies outside the first
frame's image or in its rib shadow.

Modules, one concern each (imports go one way: ``maps`` ← ``kernels`` ← ``anatomy`` ← ``scatterers`` ←
``reverberations`` ← ``scene``; ``motion`` needs none of them):

* :mod:`~usflow.sim.respiratory.scene`: :func:`simulate_respiratory`, :class:`RespiratorySequence`, the view /
  rate constants, and the scene that draws one clip and renders its frames;
* :mod:`~usflow.sim.respiratory.anatomy`: the body-coordinate anatomy and its drawing (fascia, ribs, vessels);
* :mod:`~usflow.sim.respiratory.motion`: the motion field and the breath schedule, and their drawing;
* :mod:`~usflow.sim.respiratory.maps`: numba point maps (``Y_p``, ``h``, ``φ``, ``Σ``, forward map, ``φ⁻¹``);
* :mod:`~usflow.sim.respiratory.kernels`: numba per-frame kernels (moving scatterers, placing reverberations,
  tissue labels, ground-truth flow);
* :mod:`~usflow.sim.respiratory.scatterers`: the chest-wall and deep scatterer sets;
* :mod:`~usflow.sim.respiratory.reverberations`: the A-lines and subpleural haze of the lung view.
"""

from usflow.sim.respiratory.scene import (MAX_FRAMES, MIN_FRAME_RATE_HZ, RATE_RANGE_BPM, VIEWS,  # noqa: F401
                                          RespiratorySequence, simulate_respiratory)

__all__ = ["RespiratorySequence", "simulate_respiratory"]
