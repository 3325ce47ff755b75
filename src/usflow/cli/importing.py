"""``python import.py src=FILE out_dir=DIR [force_log=CSV] [force_clock_offset_s=0.0] ...``: one DICOM image or
cine loop, or one video, as a usflow dataset (:func:`usflow.data.importing.import_scan`; configs/import.yaml)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from usflow.data.importing import import_scan


def import_file(cfg: DictConfig) -> Path:
    """Import ``cfg.src`` into ``cfg.out_dir``; return the dataset folder."""
    out = import_scan(
        cfg.src,
        cfg.out_dir,
        split=cfg.split,
        name=cfg.name,
        format=cfg.format,
        force_log=cfg.force_log,
        force_clock_offset_s=float(cfg.force_clock_offset_s),
        force_log_outside=cfg.force_log_outside,
        pixel_spacing_mm=cfg.pixel_spacing_mm,
        frame_rate_hz=cfg.frame_rate_hz,
        blank_outside_region=bool(cfg.blank_outside_region),
        region_options=OmegaConf.to_container(cfg.region),
        progress=bool(cfg.progress),
    )
    print(f"dataset written to: {out}")
    return out
