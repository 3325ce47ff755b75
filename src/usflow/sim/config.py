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
    # 5 MHz, 50 % bandwidth and a 0.7 mm lateral FWHM give speckle grains of the size measured on the
    # clinical crops of shared/data (docs/simulator.md, "Speckle calibration"): 2.8 x 5.2 px at 0.156 mm.
    image_size: int = 256
    field_of_view_mm: float = 40.0
    center_freq_mhz: float = 5.0
    speed_of_sound_m_s: float = 1540.0
    fractional_bandwidth: float = 0.5  # -6 dB, one way; pulse-echo axial FWHM 0.37 mm at 5 MHz
    focus_depth_mm: float = 20.0  # transmit focus at the femoral vessels (1-3 cm)
    lateral_fwhm_focus_mm: float = 0.7  # narrowest lateral FWHM, at the focus
    rayleigh_range_mm: float = 30.0  # dynamic receive focusing keeps the beam narrow: 0.78 mm at 0 and 40 mm
    elevation_fwhm_mm: float = 1.5  # pulse-echo elevational FWHM (Notes: the beam is 1-2 mm thick), all depths
    elevation_slab_mm: float = 4.0  # thickness of the scatterer slab around the imaging plane
    tgc_db_cm_mhz: float = 0.5  # time-gain compensation for the mean soft-tissue attenuation
    dynamic_range_db: float = 55.0  # log compression of 55 dB onto 0-255
    tissue_level_db: float = -33.0  # muscle speckle RMS relative to white (grey level 102)
    noise_db: float = -60.0  # electronic noise RMS re muscle echo at the probe face (before TGC)

    # --- diffuse scattering per tissue ---
    skin_echo: Echo = Echo(10.0, 3.0, 1.0)
    fat_echo: Echo = Echo(3.0, -8.0, 0.6)  # hypoechoic, sparse scatterers (spiky speckle)
    muscle_echo: Echo = Echo(10.0, 0.0, 0.55)
    blood_echo: Echo = Echo(2.0, -40.0, 0.18)  # nearly anechoic lumen, little attenuation
    wall_echo: Echo = Echo(10.0, 14.0, 0.8)  # diffuse (collagen) part of the vessel wall
    fascia_echo: Echo = Echo(10.0, 12.0, 0.8)  # fascia sheets, diffuse part
    bone_echo: Echo = Echo(10.0, 12.0, 20.0)  # cortex; 20 dB/cm/MHz makes the acoustic shadow

    # --- specular interfaces: line reflectors; level = coherent peak re muscle speckle RMS at the focus ---
    interface_roughness_mm: float = 0.015  # RMS depth jitter of interface points (λ/20)
    dermis_line_db: float = 10.0  # dermis / subcutaneous fat
    fascia_db: float = 18.0  # superficial fascia (fat / muscle)
    deep_fascia_db: float = 14.0  # intermuscular fascia
    septa_db: float = 8.0  # connective septa inside the fat
    vein_wall_db: float = 16.0  # intima / blood interface, thin vein wall
    artery_wall_db: float = 20.0  # thicker, stiffer arterial wall
    bone_db: float = 26.0  # bone surface

    # --- tissue mechanics of one location: each location draws every value uniformly from its range ---
    # (low, high) ranges; docs/simulator.md gives the sources. Moduli span a factor 2.5-3, the stiffening
    # exponent β a tangent-modulus rise of 4.5- to 12-fold between 5 and 30 % strain (exp(0.25 β)).
    skin_modulus_kpa: tuple[float, float] = (80.0, 240.0)
    fat_modulus_kpa: tuple[float, float] = (6.0, 18.0)  # subcutaneous fat 2-20 kPa
    muscle_modulus_kpa: tuple[float, float] = (20.0, 60.0)  # relaxed muscle 10-50, gel phantoms 5-60 kPa
    stiffening: tuple[float, float] = (6.0, 10.0)  # β, drawn per tissue
    vein_pressure_kpa: tuple[float, float] = (0.7, 2.0)  # 5-15 mmHg supine
    vein_collapse_stiffness_kpa: tuple[float, float] = (0.6, 2.4)  # thin compliant wall plus surrounding tissue
    artery_pressure_kpa: tuple[float, float] = (10.7, 13.3)  # mean 80-100 mmHg
    artery_collapse_stiffness_kpa: tuple[float, float] = (40.0, 80.0)  # thick muscular wall
    vessel_widening: float = 0.2  # γ, relative width gain of a fully closed lumen (vein and artery)
    collapse_support: float = 2.0  # collapse displacement vanishes 2 lumen radii from the centre
    strain_smoothing_mm: float = 1.0  # bonded interfaces: strain varies smoothly over ~1 mm

    # --- probe and contact of one location (drawn per location, fixed for its sequences) ---
    probe_width_mm: tuple[float, float] = (34.0, 46.0)  # contact length along the array (skin curvature)
    probe_elevation_mm: float = 10.0  # 22 N / (40 mm x 10 mm) = 55 kPa
    tilt_deg: tuple[float, float] = (-10.0, 10.0)  # in-plane rocking tilt of the probe face
    heel_toe_per_deg: float = 0.04  # contact pressure gradient: ±40 % between the edges at 10° of tilt
    friction: tuple[float, float] = (0.05, 0.4)  # gel-coupled skin-probe friction coefficient
    lateral_bulge: tuple[float, float] = (0.2, 0.45)  # in-plane share of the incompressible volume change
    palpation_x_mm: tuple[float, float] = (-20.0, 20.0)  # where the probe palpates the location
    elevation_drift_mm_per_n: tuple[float, float] = (-0.02, 0.02)  # elevational slip of the probe per newton
    max_force_n: float = 30.0  # render() accepts 0 .. max_force_n

    # --- anatomy of one random location ---
    lateral_extent_mm: float = 60.0  # the probe centre may move within ±60 mm
    depth_margin_mm: float = 16.0  # tissue below the image that compression can bring into view
    skin_thickness_mm: tuple[float, float] = (1.0, 3.0)
    fat_thickness_mm: tuple[float, float] = (2.0, 16.0)
    fascia_thickness_mm: tuple[float, float] = (0.4, 0.8)
    vein_diameter_mm: tuple[float, float] = (8.0, 14.0)
    artery_diameter_mm: tuple[float, float] = (6.0, 9.0)
    vessel_depth_mm: tuple[float, float] = (10.0, 30.0)  # centre depth of the femoral pair (1-4 cm)
    vessel_offset_mm: tuple[float, float] = (-12.0, 12.0)  # the femoral pair's midpoint beside the palpation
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
            "lateral_fwhm_focus_mm rayleigh_range_mm elevation_fwhm_mm elevation_slab_mm dynamic_range_db "
            "probe_elevation_mm strain_smoothing_mm max_force_n depth_margin_mm"
        ).split()
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.lateral_extent_mm < 0:
            raise ValueError(f"lateral_extent_mm must be >= 0, got {self.lateral_extent_mm}")
        if self.collapse_support <= 1.5:
            raise ValueError(f"collapse_support must be > 1.5 lumen radii, got {self.collapse_support}")
        if not 0.0 <= self.vessel_widening <= 0.3:
            raise ValueError(f"vessel_widening must be in [0, 0.3], got {self.vessel_widening}")
        for name in ("saphenous_probability", "deep_pair_probability", "bone_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {getattr(self, name)}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Echo) and not (value.scatterers_per_cell > 0 and value.attenuation_db_cm_mhz >= 0):
                raise ValueError(f"{f.name}: scatterers_per_cell must be > 0 and attenuation >= 0, got {value}")
        positive_ranges = (
            "skin_thickness_mm fat_thickness_mm fascia_thickness_mm vein_diameter_mm artery_diameter_mm vessel_depth_mm "
            "skin_modulus_kpa fat_modulus_kpa muscle_modulus_kpa stiffening vein_pressure_kpa vein_collapse_stiffness_kpa "
            "artery_pressure_kpa artery_collapse_stiffness_kpa probe_width_mm"
        ).split()
        signed_ranges = "tilt_deg friction lateral_bulge palpation_x_mm elevation_drift_mm_per_n vessel_offset_mm".split()
        for name in positive_ranges + signed_ranges:
            value = getattr(self, name)
            if not (isinstance(value, tuple) and len(value) == 2 and all(map(math.isfinite, value)) and value[0] <= value[1]):
                raise ValueError(f"{name} must be a range (low, high) with low <= high, got {value!r}")
            if name in positive_ranges and value[0] <= 0:
                raise ValueError(f"{name} must be a range (low, high) with 0 < low <= high, got {value!r}")
        if self.heel_toe_per_deg < 0 or self.heel_toe_per_deg * max(map(abs, self.tilt_deg)) >= 1.0:
            raise ValueError(f"heel_toe_per_deg must be >= 0 and keep the contact pressure positive at the largest tilt, got {self.heel_toe_per_deg}")
        if not (0.0 <= self.lateral_bulge[0] and self.lateral_bulge[1] < 1.0):
            raise ValueError(f"lateral_bulge must lie in [0, 1), got {self.lateral_bulge}")
        if self.friction[0] < 0 or max(map(abs, self.tilt_deg)) >= 45.0:
            raise ValueError(f"friction must be >= 0 and |tilt_deg| < 45, got {self.friction} and {self.tilt_deg}")
        if self.elevation_margin_mm <= 0:
            raise ValueError(f"elevation_slab_mm ({self.elevation_slab_mm}) must exceed the elevational beam (2 σ each "
                             f"side) plus the largest drift (max |elevation_drift_mm_per_n| · max_force_n)")
        if max(map(abs, self.palpation_x_mm)) > self.lateral_extent_mm:
            raise ValueError(f"palpation_x_mm must lie within ±lateral_extent_mm ({self.lateral_extent_mm}), got {self.palpation_x_mm}")

    @property
    def pixel_spacing_mm(self) -> float:
        """Side of one (square) pixel in mm: ``field_of_view_mm / image_size``."""
        return self.field_of_view_mm / self.image_size

    @property
    def elevation_sigma_mm(self) -> float:
        """σ (mm) of the Gaussian pulse-echo elevational beam profile (``elevation_fwhm_mm`` / 2.355)."""
        return self.elevation_fwhm_mm / (2.0 * math.sqrt(2.0 * math.log(2.0)))

    @property
    def elevation_margin_mm(self) -> float:
        """Largest extra elevational offset of the probe (``render(elevation_mm=...)``) that the scatterer slab
        still fills: half the slab minus 2 beam σ (weight e⁻², 0.5 % of the echo energy beyond) minus the
        largest force drift (0.09 mm by default: elevational offsets come from the drift)."""
        drift = max(map(abs, self.elevation_drift_mm_per_n)) * self.max_force_n
        return self.elevation_slab_mm / 2 - 2.0 * self.elevation_sigma_mm - drift

    @property
    def wavelength_mm(self) -> float:
        """Acoustic wavelength at the centre frequency (0.308 mm at 5 MHz)."""
        return self.speed_of_sound_m_s / (self.center_freq_mhz * 1e3)
