"""What differs from location to location besides the anatomy: tissue mechanics, probe contact and pose.

Each location (seed) draws every value uniformly from its :class:`~usflow.sim.config.PhantomConfig` range,
so two locations compress differently under the same force: a benchmark then needs the images, not a
template of the average compression. The values are fixed for every sequence of the location.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usflow.sim.config import Elastic, PhantomConfig, VesselMechanics

__all__ = ["Location", "draw_location"]


@dataclass(frozen=True)
class Location:
    """Mechanics and probe contact of one location.

    skin, fat, muscle: strain-stiffening laws (muscle is also the host of vessels, walls and fascia);
    vein, artery: tube-law collapse of the lumens; probe_width_mm: contact length along the array;
    tilt_deg: in-plane rocking tilt of the probe face (positive: the probe axis leans toward +x with depth);
    heel_toe: relative contact-pressure gradient, pressure ``p̄ (1 + heel_toe · ξ / (w/2))`` across the face;
    friction: skin-probe friction coefficient (limits the tangential traction of a tilted probe);
    lateral_bulge: in-plane share of the incompressible volume change (the rest leaves the plane in elevation);
    palpation_x_mm: lateral probe position of palpation sequences;
    elevation_drift_mm_per_n: elevational slip of the probe per newton of force (out-of-plane motion).
    """

    skin: Elastic
    fat: Elastic
    muscle: Elastic
    vein: VesselMechanics
    artery: VesselMechanics
    probe_width_mm: float
    tilt_deg: float
    heel_toe: float
    friction: float
    lateral_bulge: float
    palpation_x_mm: float
    elevation_drift_mm_per_n: float

    @property
    def tilt_slope(self) -> float:
        """``tan(tilt)``: lateral offset of the probe axis per mm of depth."""
        return math.tan(math.radians(self.tilt_deg))

    @property
    def tangential_ratio(self) -> float:
        """Signed tangential / normal traction under the probe: ``tan(tilt)`` while the skin sticks, the
        friction coefficient once the probe slides (Coulomb)."""
        return math.copysign(min(abs(self.tilt_slope), self.friction), self.tilt_deg)


def draw_location(seed: int, config: PhantomConfig) -> Location:
    """The mechanics and probe contact of location ``seed`` (same seed and config → the same values)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x10CA7]))

    def draw(name: str) -> float:
        return float(rng.uniform(*getattr(config, name)))

    def elastic(name: str) -> Elastic:
        return Elastic(draw(name), draw("stiffening"))

    tilt = draw("tilt_deg")
    return Location(
        skin=elastic("skin_modulus_kpa"),
        fat=elastic("fat_modulus_kpa"),
        muscle=elastic("muscle_modulus_kpa"),
        vein=VesselMechanics(draw("vein_pressure_kpa"), draw("vein_collapse_stiffness_kpa"), config.vessel_widening),
        artery=VesselMechanics(draw("artery_pressure_kpa"), draw("artery_collapse_stiffness_kpa"), config.vessel_widening),
        probe_width_mm=draw("probe_width_mm"),
        tilt_deg=tilt,
        heel_toe=config.heel_toe_per_deg * tilt,
        friction=draw("friction"),
        lateral_bulge=draw("lateral_bulge"),
        palpation_x_mm=draw("palpation_x_mm"),
        elevation_drift_mm_per_n=draw("elevation_drift_mm_per_n"),
    )
