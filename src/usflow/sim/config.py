"""Parameters of the phantom simulator, with the physical reason for every default.

All lengths are in mm, pressures and moduli in kPa, forces in N, frequencies in MHz. The numbers are
chosen inside the ranges of ``shared/PHANTOM_NOTES.md``; ``docs/simulator.md`` lists them with their
sources. :class:`PhantomConfig` is frozen (hashable), so derived tables can be cached per config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from numbers import Integral

__all__ = ["SIMULATOR_VERSION", "Echo", "Elastic", "VesselMechanics", "PhantomConfig"]

# Bumped whenever a change alters what the simulator renders for the same seed and config. Datasets record
# it (``dataset.json``) and the default dataset's folder name carries it, so frames of different simulator
# versions are never mixed. 1: fixed tissue and probe per seed, 2-D scatterers; 2: per-location anatomy,
# mechanics and probe placement, elevational scatterer slab, speckle calibrated to clinical frames.
SIMULATOR_VERSION = 2


@dataclass(frozen=True)
class Echo:
    """Acoustic properties of one tissue type.

    scatterers_per_cell: mean number of point scatterers per resolution cell (≥ 10 gives fully
        developed, Rayleigh speckle; fewer gives sparse, spiky speckle).
    echogenicity_db: mean backscattered intensity relative to muscle (dB).
    attenuation_db_cm_mhz: attenuation coefficient (dB / cm / MHz, one way).
    """

    scatterers_per_cell: float
    echogenicity_db: float
    attenuation_db_cm_mhz: float


@dataclass(frozen=True)
class Elastic:
    """Strain-stiffening (exponential, Fung-type) law ``σ = E0 / β · (exp(β ε) − 1)`` in compression.

    modulus_kpa: small-strain Young's modulus E0 (kPa).
    stiffening: exponent β; the tangent modulus ``E0 · exp(β ε)`` grows ``exp(0.25 β)``-fold between
        5 % and 30 % strain (β = 6: 4.5-fold, the "several-fold" of soft tissue).
    """

    modulus_kpa: float
    stiffening: float


@dataclass(frozen=True)
class VesselMechanics:
    """Collapse of a vessel lumen under external pressure (Shapiro's tube law).

    The lumen area ratio is ``A / A0 = (1 + max(σ − pressure, 0) / collapse_stiffness)^(−2/3)`` with σ the
    probe-induced vertical stress at the vessel centre. While the vertical axis shrinks to ``S_y`` the width
    grows to ``1 + widening · (1 − S_y)`` (wall nearly inextensible, partly confined by the tissue around).

    pressure_kpa: internal (venous or arterial) pressure.
    collapse_stiffness_kpa: effective collapse stiffness K of wall plus surrounding gel.
    widening: γ, relative width gain of a fully closed lumen.
    """

    pressure_kpa: float
    collapse_stiffness_kpa: float
    widening: float


@dataclass(frozen=True)
class PhantomConfig:
    """Scanner, tissue and anatomy parameters of the CAE-blue-gel-like femoral phantom (see module doc)."""

    # --- scanner and image (linear array 5-12 MHz, 40 mm wide, 4 cm deep; square pixels) ---
    image_size: int = 256
    field_of_view_mm: float = 40.0
    center_freq_mhz: float = 7.5
    speed_of_sound_m_s: float = 1540.0
    fractional_bandwidth: float = 0.5  # -6 dB, one way; pulse-echo axial FWHM 0.25 mm at 7.5 MHz
    focus_depth_mm: float = 20.0  # transmit focus at the femoral vessels (1-3 cm)
    lateral_fwhm_focus_mm: float = 0.5  # narrowest lateral FWHM, at the focus
    rayleigh_range_mm: float = 12.0  # lateral FWHM doubles 20.8 mm from the focus: 0.97 mm at 0 and 40 mm
    tgc_db_cm_mhz: float = 0.5  # time-gain compensation for the mean soft-tissue attenuation
    dynamic_range_db: float = 55.0  # log compression of 55 dB onto 0-255
    tissue_level_db: float = -33.0  # muscle speckle RMS relative to white (grey level 102)
    noise_db: float = -50.0  # electronic noise RMS re muscle echo at the probe face (before TGC)

    # --- diffuse scattering per tissue ---
    skin_echo: Echo = Echo(10.0, 3.0, 1.0)
    fat_echo: Echo = Echo(3.0, -8.0, 0.6)  # hypoechoic, sparse scatterers (spiky speckle)
    muscle_echo: Echo = Echo(10.0, 0.0, 0.55)
    blood_echo: Echo = Echo(2.0, -40.0, 0.18)  # nearly anechoic lumen, little attenuation
    wall_echo: Echo = Echo(10.0, 14.0, 0.8)  # diffuse (collagen) part of the vessel wall
    fascia_echo: Echo = Echo(10.0, 12.0, 0.8)  # fascia sheets, diffuse part
    bone_echo: Echo = Echo(10.0, 12.0, 20.0)  # cortex; 20 dB/cm/MHz makes the acoustic shadow

    # --- specular interfaces: line reflectors; level = coherent peak re muscle speckle RMS at the focus ---
    interface_roughness_mm: float = 0.015  # RMS depth jitter of interface points (λ/14): 3.7 dB less coherent
    dermis_line_db: float = 10.0  # dermis / subcutaneous fat
    fascia_db: float = 18.0  # superficial fascia (fat / muscle)
    deep_fascia_db: float = 14.0  # intermuscular fascia
    septa_db: float = 8.0  # connective septa inside the fat
    vein_wall_db: float = 16.0  # intima / blood interface, thin vein wall
    artery_wall_db: float = 20.0  # thicker, stiffer arterial wall
    bone_db: float = 26.0  # bone surface

    # --- probe and tissue mechanics ---
    probe_width_mm: float = 40.0  # contact length along the array
    probe_elevation_mm: float = 10.0  # 22 N / (40 mm x 10 mm) = 55 kPa
    skin_elastic: Elastic = Elastic(100.0, 6.0)
    fat_elastic: Elastic = Elastic(15.0, 6.0)
    muscle_elastic: Elastic = Elastic(40.0, 6.0)  # also the blue gel (10-50 kPa)
    lateral_bulge: float = 0.3  # in-plane share of the incompressible volume change (rest: elevation)
    strain_smoothing_mm: float = 1.0  # bonded interfaces: strain varies smoothly over ~1 mm
    vein: VesselMechanics = VesselMechanics(1.5, 1.2, 0.2)  # 11 mmHg, thin compliant wall
    artery: VesselMechanics = VesselMechanics(12.0, 60.0, 0.2)  # 90 mmHg, thick wall
    collapse_support: float = 2.5  # collapse displacement vanishes 2.5 lumen radii from the centre
    max_force_n: float = 30.0  # render() accepts 0 .. max_force_n

    # --- anatomy of one random location ---
    lateral_extent_mm: float = 60.0  # the probe centre may move within ±60 mm
    depth_margin_mm: float = 16.0  # tissue below the image that compression can bring into view
    skin_thickness_mm: tuple[float, float] = (1.5, 2.5)
    fat_thickness_mm: tuple[float, float] = (3.0, 9.0)
    fascia_thickness_mm: tuple[float, float] = (0.4, 0.8)
    vein_diameter_mm: tuple[float, float] = (8.0, 12.0)
    artery_diameter_mm: tuple[float, float] = (6.0, 9.0)
    vessel_depth_mm: tuple[float, float] = (12.0, 28.0)  # centre depth of the femoral pair (1-3 cm)
    saphenous_probability: float = 0.35
    deep_pair_probability: float = 0.5
    bone_probability: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.image_size, Integral) or isinstance(self.image_size, bool):
            raise ValueError(f"image_size must be an int, got {self.image_size!r}")
        object.__setattr__(self, "image_size", int(self.image_size))
        if self.image_size < 64 or self.image_size % 8:
            raise ValueError(f"image_size must be a multiple of 8 and at least 64, got {self.image_size}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value}")
        positive = (
            "field_of_view_mm center_freq_mhz speed_of_sound_m_s fractional_bandwidth focus_depth_mm "
            "lateral_fwhm_focus_mm rayleigh_range_mm dynamic_range_db probe_width_mm probe_elevation_mm "
            "strain_smoothing_mm max_force_n depth_margin_mm"
        ).split()
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.lateral_extent_mm < 0:
            raise ValueError(f"lateral_extent_mm must be >= 0, got {self.lateral_extent_mm}")
        if not 0.0 <= self.lateral_bulge < 1.0:
            raise ValueError(f"lateral_bulge must be in [0, 1), got {self.lateral_bulge}")
        if self.collapse_support <= 1.5:
            raise ValueError(f"collapse_support must be > 1.5 lumen radii, got {self.collapse_support}")
        for name in ("saphenous_probability", "deep_pair_probability", "bone_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {getattr(self, name)}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Echo) and not (value.scatterers_per_cell > 0 and value.attenuation_db_cm_mhz >= 0):
                raise ValueError(f"{f.name}: scatterers_per_cell must be > 0 and attenuation >= 0, got {value}")
            if isinstance(value, Elastic) and not (value.modulus_kpa > 0 and value.stiffening > 0):
                raise ValueError(f"{f.name}: modulus_kpa and stiffening must be > 0, got {value}")
        for name in ("vein", "artery"):
            mech = getattr(self, name)
            if mech.collapse_stiffness_kpa <= 0 or not 0.0 <= mech.widening <= 0.3:
                raise ValueError(f"{name}: collapse_stiffness_kpa must be > 0 and widening in [0, 0.3], got {mech}")
        for name in ("skin_thickness_mm", "fat_thickness_mm", "fascia_thickness_mm", "vein_diameter_mm", "artery_diameter_mm", "vessel_depth_mm"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be a range (low, high) with 0 < low <= high, got {(lo, hi)}")

    @property
    def pixel_spacing_mm(self) -> float:
        """Side of one (square) pixel in mm: ``field_of_view_mm / image_size``."""
        return self.field_of_view_mm / self.image_size

    @property
    def wavelength_mm(self) -> float:
        """Acoustic wavelength at the centre frequency (0.205 mm at 7.5 MHz)."""
        return self.speed_of_sound_m_s / (self.center_freq_mhz * 1e3)
