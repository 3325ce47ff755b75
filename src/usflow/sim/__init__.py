"""Physically motivated ultrasound phantom simulator (CAE blue-gel-like femoral vein and artery).

Random anatomy per seed (:mod:`~usflow.sim.anatomy`), strain-stiffening probe compression with collapsing
veins (:mod:`~usflow.sim.mechanics`, :mod:`~usflow.sim.collapse`, :mod:`~usflow.sim.deformation`), B-mode
from moving scatterers (:mod:`~usflow.sim.scatterers`, :mod:`~usflow.sim.psf`, :mod:`~usflow.sim.bmode`),
frames with masks and ground-truth flow (:mod:`~usflow.sim.scene`) and the thesis' sequence kinds
(:mod:`~usflow.sim.sequences`). See ``docs/simulator.md``.
"""

from usflow.sim.config import SIMULATOR_VERSION, PhantomConfig
from usflow.sim.needle import CURVATURES, NeedleSequence, simulate_needle
from usflow.sim.respiratory import RespiratorySequence, simulate_respiratory
from usflow.sim.scene import PhantomScene, SimFrame
from usflow.sim.sequences import SimSequence, simulate_palpation, simulate_scanning, simulate_scanning_paired

__all__ = ["SIMULATOR_VERSION", "PhantomConfig", "PhantomScene", "SimFrame", "SimSequence", "simulate_palpation", "simulate_scanning",
           "simulate_scanning_paired",
           "CURVATURES", "NeedleSequence", "simulate_needle", "RespiratorySequence", "simulate_respiratory"]
