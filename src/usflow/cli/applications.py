"""``python eval.py task=respiratory | task=needle``: the registration applications of thesis 4.4.2-4.4.3 on
force-free video datasets, every configured method and checkpoint side by side (tables, figures, videos)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar
from usflow.cli.common import log
from usflow.data.format import DatasetFormatError, SequenceInfo, read_dataset
from usflow.data.generate import fresh_test_set_name, generate_fresh_test_set
from usflow.eval.needle import needle_tip_errors
from usflow.eval.respiratory import (breathing_rate, mean_magnitude, motion_signal, residual_displacement, tissue_region,
                                     tracking_region)
from usflow.eval.tables import write_tables
from usflow.eval.video_figures import image_strip, respiratory_figure, write_side_by_side_video
from usflow.flow import warp
from usflow.registration import registrar_for
from usflow.streaming import StreamingRegistrar, register_sequence, takes_warm_start
from usflow.result_files import save_figure

RESPIRATORY_COLUMNS = {
    "rate_true_bpm": ("true rate /min", "{:.2f}"),
    "rate_bpm": ("estimated rate /min", "{:.2f}"),
    "rate_error_bpm": ("rate error /min", "{:.2f}"),
    "rate_error_worst_bpm": ("worst rate error /min", "{:.2f}"),
    "before_gt_px": ("before px (GT)", "{:.3f}"),
    "after_gt_px": ("after px (GT)", "{:.3f}"),
    "after_gt_pct": ("after / before % (GT)", "{:.1f}"),
    "before_rereg_px": ("before px (re-registered)", "{:.3f}"),
    "after_rereg_px": ("after px (re-registered)", "{:.3f}"),
    "ms_per_frame": ("ms/frame", "{:.1f}"),
}
NEEDLE_COLUMNS = {
    "n_sequences": ("sequences", "{}"),
    "nte_px": ("NTE px", "{:.3f}"),
    "nte_mm": ("NTE mm", "{:.3f}"),
    "nte_unregistered_px": ("NTE unregistered px", "{:.3f}"),
    "improved_pct": ("pairs improved %", "{:.1f}"),
    "ms_per_pair": ("ms/pair", "{:.1f}"),
}


def application_methods(cfg: DictConfig) -> dict[str, Registrar]:
    """``cfg.video.rows`` (names of ``cfg.methods``) and every ``cfg.ckpt_path`` network or pipeline, by table name."""
    from usflow.cli.evaluate import checkpoint_tasks

    unknown = [name for name in cfg.video.rows if name not in cfg.methods]
    if unknown:
        raise ValueError(f"video.rows: {unknown[0]!r} is not a configured method; expected names among {', '.join(cfg.methods)}")
    tasks = [instantiate(cfg.methods[name]) for name in cfg.video.rows]
    tasks += checkpoint_tasks(cfg)
    methods: dict[str, Registrar] = {}
    for task in tasks:
        if task.name in methods:
            raise ValueError(f"methods: two methods are named {task.name!r}; expected distinct names")
        methods[task.name] = task.net.eval()
    return methods


def video_sequences(cfg: DictConfig, kind: str) -> tuple[list[SequenceInfo], float]:
    """The sequences of ``cfg.video.split`` in ``cfg.video.root`` (``None``: the default fresh test set of ``kind``,
    simulated on first use) and the pixel spacing; a one-line error when the dataset is of another kind."""
    root = cfg.video.root
    if root is None:
        kwargs = {"kind": kind, "n_locations": int(cfg.video.n_locations[kind]), "image_size": int(cfg.video.image_size)}
        sequence_kwargs = OmegaConf.to_container(cfg.video.datasets[kind].sequence_kwargs)
        root = generate_fresh_test_set(Path(cfg.paths.data_dir) / fresh_test_set_name(**kwargs), reuse=True,
                                       sequence_kwargs=sequence_kwargs, **kwargs)
    dataset = read_dataset(root)
    if dataset.info.kind != kind:
        raise DatasetFormatError(f"{Path(root) / 'dataset.json'}: kind is {dataset.info.kind!r}; task={kind} needs a "
                                 f"{kind} dataset (python generate.py dataset={kind} ...)")
    sequences = dataset.split(cfg.video.split)
    limit = cfg.video.get("max_sequences")
    return (sequences[:limit] if limit else sequences), dataset.info.pixel_spacing_mm


def load_frames(seq: SequenceInfo) -> np.ndarray:
    """``(N, H, W)`` uint8 frames of a sequence."""
    return np.stack([(seq.load_image(i) * 255).round().astype(np.uint8) for i in range(len(seq))])


# ------------------------------------------------------------------------------------------------ respiratory


def evaluate_respiratory(cfg: DictConfig) -> list[dict]:
    """Table 4.2 extended: per sequence and method, the breathing rate and its error, the displacement before and
    after compensation by ground truth and by re-registration; ``respiratory.md/.csv``, a figure per sequence,
    and for the first sequence an image strip and an mp4 per method (``cfg.respiratory.write_video``)."""
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    methods = application_methods(cfg)
    measure = registrar_for(cfg.respiratory.measure_with)
    sequences, _ = video_sequences(cfg, "respiratory")
    rows = []
    for k, seq in enumerate(sequences):
        frames = load_frames(seq)
        fps = float(seq.attributes.get("frame_rate_hz") or 1.0 / np.median(np.diff(seq.time_s)))
        truth = np.stack([seq.load_flow(i) for i in range(len(seq))]) if seq.has_flow else None
        tissue, region = tissue_region(frames[0]), tracking_region(frames[0])
        before_rereg = _rereg_displacement(measure, frames[0], frames, tissue)
        before_gt = residual_displacement(np.zeros_like(truth), truth) if truth is not None else None
        after, spectra = {}, {}
        for name, net in methods.items():
            log.info("respiratory: %s on %s (%d frames)", name, seq.name, len(seq))
            start = time.perf_counter()
            warm = bool(cfg.respiratory.warm_start) and takes_warm_start(net)
            flows = register_sequence(frames, registrar=net, fixed_role="deformed", warm_start=warm,
                                      restart_when_worse=bool(cfg.respiratory.restart_when_worse), progress=True)
            seconds = time.perf_counter() - start
            compensated = np.stack([np.clip(warp(f / 255.0, v) * 255, 0, 255).round().astype(np.uint8)
                                    for f, v in zip(frames, flows)])
            spectra[name] = breathing_rate(motion_signal(flows, region), fps, band_bpm=tuple(cfg.respiratory.band_bpm))
            row = _respiratory_row(name, seq, spectra[name], before_rereg,
                                   _rereg_displacement(measure, frames[0], compensated, tissue), seconds)
            if truth is not None:
                after[name] = residual_displacement(flows, truth)
                row.update(before_gt_px=float(before_gt[1:].mean()), after_gt_px=float(after[name][1:].mean()))
                row["after_gt_pct"] = 100 * row["after_gt_px"] / row["before_gt_px"]
            rows.append(row)
            if k == 0 and cfg.respiratory.write_video:
                _write_compensation_media(out_dir, seq, name, frames, compensated, fps)
        fig = respiratory_figure(np.arange(len(seq)) / fps, before_gt if before_gt is not None else before_rereg,
                                 after, spectra, seq.attributes.get("rate_bpm"), title=seq.name)
        save_figure(fig, out_dir / f"respiratory_{seq.name}.png", dpi=100)
    rows += _respiratory_summary(rows)
    md, _ = write_tables(rows, out_dir, "respiratory", RESPIRATORY_COLUMNS)
    print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return rows


def _rereg_displacement(measure: Registrar, first: np.ndarray, frames: np.ndarray, region: np.ndarray) -> np.ndarray:
    """Mean ``|flow|`` over ``region`` that ``measure`` finds between ``first`` and each frame ``(T,)``."""
    stream = StreamingRegistrar(measure, first, fixed_role="deformed", warm_start=False)
    return mean_magnitude(np.stack([stream(f) for f in frames]), region)


def _respiratory_row(name: str, seq: SequenceInfo, spectrum, before_rereg, after_rereg, seconds: float) -> dict:
    row = {"method": name, "pair_set": seq.name, "n_pairs": len(seq), "rate_bpm": spectrum.rate_bpm,
           "before_rereg_px": float(before_rereg[1:].mean()), "after_rereg_px": float(after_rereg[1:].mean()),
           "ms_per_frame": 1000 * seconds / len(seq)}
    true_rate = seq.attributes.get("rate_bpm")
    if true_rate is not None:
        row.update(rate_true_bpm=float(true_rate), rate_error_bpm=abs(spectrum.rate_bpm - float(true_rate)))
    return row


def _respiratory_summary(rows: list[dict]) -> list[dict]:
    """One "all sequences" row per method: means, and the worst rate error."""
    out = []
    for name in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == name]
        summary = {"method": name, "pair_set": "all sequences", "n_pairs": sum(r["n_pairs"] for r in mine)}
        for key in RESPIRATORY_COLUMNS:
            values = [r[key] for r in mine if key in r]
            if values and key not in ("rate_bpm", "rate_true_bpm", "rate_error_worst_bpm"):
                summary[key] = float(np.mean(values))
        errors = [r["rate_error_bpm"] for r in mine if "rate_error_bpm" in r]
        if errors:
            summary["rate_error_worst_bpm"] = float(np.max(errors))
        out.append(summary)
    return out


def _write_compensation_media(out_dir: Path, seq: SequenceInfo, name: str, frames: np.ndarray, compensated: np.ndarray,
                              fps: float) -> None:
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
    panels = {"original": frames, f"compensated ({name})": compensated}
    write_side_by_side_video(panels, out_dir / f"respiratory_{seq.name}_{safe}.mp4", fps=fps)
    image_strip(panels, [f"{t:.1f} s" for t in np.arange(len(frames)) / fps], out_dir / f"respiratory_{seq.name}_{safe}_strip.png")


# ------------------------------------------------------------------------------------------------ needle


def evaluate_needle(cfg: DictConfig) -> list[dict]:
    """Table 4.3 extended: the mean NTE (px, mm) of every method over the annotated pairs ``(t, t + gap)`` of all
    sequences and per curvature class, the unregistered NTE, and each network with the warm start from the
    previous flow map and from zero; ``needle.md/.csv``."""
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sequences, spacing = video_sequences(cfg, "needle")
    missing = [seq.path for seq in sequences if seq.needle_tips is None]
    if missing:
        raise DatasetFormatError(f"{missing[0]}: task=needle needs needle.csv (frame,tip_x,tip_y) in every sequence")
    variants = {}
    for name, net in application_methods(cfg).items():
        if takes_warm_start(net) and _is_network(net):
            variants[f"{name} + previous flow"] = (net, True)
            variants[f"{name} + zero flow"] = (net, False)
        else:
            variants[name] = (net, False)
    values: dict[str, dict[str, list]] = {}
    for seq in tqdm(sequences, desc="needle sequences", unit="seq"):
        frames = load_frames(seq)
        group = str(seq.attributes.get("curvature", "unknown"))
        for name, (net, warm) in variants.items():
            errors = needle_tip_errors(frames, seq.needle_tips, net, gap=int(cfg.needle.gap), warm_start=warm)
            for pair_set in ("all", group):
                v = values.setdefault(name, {}).setdefault(pair_set, {"nte": [], "nte0": [], "sec": [], "seq": set()})
                v["nte"] += errors["nte"].tolist()
                v["nte0"] += errors["nte_unregistered"].tolist()
                v["sec"] += errors["seconds"].tolist()
                v["seq"].add(seq.name)
    rows = [_needle_row(name, pair_set, v, spacing) for name, by_set in values.items() for pair_set, v in by_set.items()]
    md, _ = write_tables(rows, out_dir, "needle", NEEDLE_COLUMNS)
    print(md.read_text())
    print(f"outputs written to: {out_dir}")
    return rows


def _is_network(net: Registrar) -> bool:
    """A registrar with learned parameters (RAFT, FlowNet, or a pipeline holding one): warm-start rows both ways."""
    return any(True for _ in net.parameters())


def _needle_row(name: str, pair_set: str, v: dict, spacing: float) -> dict:
    nte, nte0 = np.asarray(v["nte"]), np.asarray(v["nte0"])
    return {"method": name, "pair_set": pair_set, "n_pairs": len(nte), "n_sequences": len(v["seq"]),
            "nte_px": float(nte.mean()), "nte_mm": float(nte.mean() * spacing), "nte_unregistered_px": float(nte0.mean()),
            "improved_pct": float(100 * np.mean(nte < nte0)), "ms_per_pair": float(1000 * np.mean(v["sec"]))}
