"""Tissue labels and the acoustic properties each label takes from the config."""

from __future__ import annotations

from enum import IntEnum

from usflow.sim.config import Echo, PhantomConfig

__all__ = ["TissueType", "echo_table"]


class TissueType(IntEnum):
    """Tissue label of a point (uint8 in label images)."""

    GEL = 0  # coupling gel above the skin (Y < 0): no echo, no attenuation
    SKIN = 1
    FAT = 2
    MUSCLE = 3
    VEIN = 4  # venous lumen (blood)
    ARTERY = 5  # arterial lumen (blood)
    WALL = 6  # vessel wall, between lumen and outer boundary
    BONE = 7
    FASCIA = 8  # thin collagen sheet (superficial and intermuscular fascia)


def echo_table(config: PhantomConfig) -> dict[TissueType, Echo]:
    """Acoustic properties of every echoing tissue label."""
    return {
        TissueType.SKIN: config.skin_echo,
        TissueType.FAT: config.fat_echo,
        TissueType.MUSCLE: config.muscle_echo,
        TissueType.VEIN: config.blood_echo,
        TissueType.ARTERY: config.blood_echo,
        TissueType.WALL: config.wall_echo,
        TissueType.BONE: config.bone_echo,
        TissueType.FASCIA: config.fascia_echo,
    }
