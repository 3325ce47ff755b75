"""Which folder a training run writes into, and which checkpoint it resumes from.

``python train.py ... ckpt_path=last`` resumes the newest run of ``outputs/<task>/runs/`` that has a
``checkpoints/last.ckpt`` (for a recipe, in one of its stage folders), in that same folder, so that its
checkpoints, best-checkpoint record and logs continue. ``ckpt_path=<run folder>/checkpoints/<file>.ckpt`` resumes
that run in its folder. A checkpoint outside a run folder starts a new run from it. A new run never writes into
a folder that already holds another run's checkpoints or results.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

__all__ = ["LAST", "run_dir", "hydra_subdir", "run_folder_of", "newest_resumable_run", "resume_checkpoint", "require_unused"]

LAST = "last"
RUN_RESULTS = ("checkpoints/*.ckpt", "*.md", "*.csv")  # what marks a folder as holding a run (tables: *.md, *.csv)


def run_folder_of(checkpoint: str | Path) -> Path | None:
    """The run folder a checkpoint belongs to (``<run>/checkpoints/<file>.ckpt`` beside ``<run>/config.yaml``), or
    ``None`` for a checkpoint kept elsewhere."""
    checkpoint = Path(checkpoint)
    run = checkpoint.parent.parent
    return run if checkpoint.parent.name == "checkpoints" and (run / "config.yaml").is_file() else None


def newest_resumable_run(runs_dir: str | Path) -> Path:
    """The newest folder of ``runs_dir`` (by name: a timestamp) with a ``last.ckpt`` of its own or of a recipe
    stage; a one-line error when there is none."""
    runs_dir = Path(runs_dir)
    runs = sorted((p for p in runs_dir.glob("*") if p.is_dir()), reverse=True) if runs_dir.is_dir() else []
    for run in runs:
        if (run / "checkpoints" / "last.ckpt").is_file() or any(run.glob("*/checkpoints/last.ckpt")):
            return run
    raise FileNotFoundError(f"ckpt_path=last: no run in {runs_dir} has a checkpoints/last.ckpt to resume")


def run_dir(ckpt_path: str | None, runs_dir: str, stamp: str) -> str:
    """Hydra's run folder (``${usflow.run_dir:${ckpt_path},<runs dir>,<timestamp>}`` in train.yaml): the resumed
    run's folder for ``ckpt_path=last`` or a checkpoint inside a run folder, a new ``<runs_dir>/<stamp>``
    otherwise."""
    if _starts_new_run(ckpt_path):
        return f"{runs_dir}/{stamp}"
    if ckpt_path == LAST:
        return str(newest_resumable_run(runs_dir))
    run = run_folder_of(ckpt_path)
    return str(run) if run is not None else f"{runs_dir}/{stamp}"


def hydra_subdir(ckpt_path: str | None, stamp: str) -> str:
    """Where Hydra records a job's config in its run folder: ``.hydra``, and ``.hydra/resumed_<stamp>`` for a resumed
    run, so that the first record is kept."""
    return ".hydra" if _starts_new_run(ckpt_path) else f".hydra/resumed_{stamp}"


def _starts_new_run(ckpt_path: str | None) -> bool:
    """Whether a resolver's ``${ckpt_path}`` says no checkpoint (OmegaConf passes null as None, or as text)."""
    return ckpt_path in (None, "", "None", "null")


def resume_checkpoint(ckpt_path: str | None, out_dir: str | Path) -> Path | None:
    """The checkpoint ``ckpt_path`` names for a run writing to ``out_dir``: ``last`` is its own
    ``checkpoints/last.ckpt``; a one-line error for a file that is not there."""
    if ckpt_path in (None, ""):
        return None
    path = Path(out_dir) / "checkpoints" / "last.ckpt" if ckpt_path == LAST else Path(ckpt_path)
    if not path.is_file():
        where = f" in {out_dir}" if ckpt_path == LAST else ""
        raise FileNotFoundError(f"ckpt_path={ckpt_path}: no checkpoint {path}{where} (expected a Lightning .ckpt)")
    return path


def require_unused(out_dir: str | Path, checkpoint: Path | None) -> None:
    """A one-line :class:`FileExistsError` when ``out_dir`` holds another run's checkpoints or results; a run
    resumed from a checkpoint of its own folder may continue there, unless it has finished (its results exist)."""
    out_dir = Path(out_dir)
    resuming = checkpoint is not None and checkpoint.resolve().parent.parent == out_dir.resolve()
    held = [p for pattern in RUN_RESULTS for p in sorted(out_dir.glob(pattern))]
    if resuming:
        held = [p for p in held if p.suffix != ".ckpt"]
        if held:
            raise FileExistsError(f"ckpt_path={checkpoint}: the run in {out_dir} has finished ({held[0].name} exists); "
                                  "to train on from it, start a new run from its weights")
    elif held:
        raise FileExistsError(f"paths.output_dir={out_dir}: holds another run's outputs ({held[0].relative_to(out_dir)}); "
                              "choose a new folder (a training run: or resume it with ckpt_path=last)")


OmegaConf.register_new_resolver("usflow.run_dir", run_dir, replace=True)
OmegaConf.register_new_resolver("usflow.hydra_subdir", hydra_subdir, replace=True)
