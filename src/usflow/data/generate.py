"""Write phantom-simulator datasets in the usflow format (``generate.py`` and the default datasets).

The benchmark's data protocol:

- A dataset of data seed ``seed`` simulates its sequence ``i`` (one location: one anatomy) with simulator
  seed ``seed * SEED_STRIDE + i``. Its ``train`` split fits models and its ``val`` split is where every
  choice (hyper-parameters, checkpoints, stages) is made.
- The **fresh test set** simulates its location ``i`` with seed ``FRESH_TEST_SEED_BASE + i``, a range no
  dataset may reach (:func:`generate_dataset` refuses such seeds), so it is the same set for every data
  seed and shares no location with any train or val split. It is only ever tested on, never used for a choice.
- Every dataset records the :data:`~usflow.sim.SIMULATOR_VERSION` that rendered it; the default folders carry
  it in their names and a default folder that records another version is refused, never reused.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from concurrent.futures import ProcessPoolExecutor, as_completed
from numbers import Integral
from pathlib import Path

from tqdm.auto import tqdm

from usflow.data.format import (DatasetInfo, new_dataset_folder, read_dataset_info, require_new_folder,
                                write_dataset_info, write_sequence)
from usflow.sim import (SIMULATOR_VERSION, PhantomConfig, simulate_needle, simulate_palpation, simulate_respiratory,
                        simulate_scanning, simulate_scanning_paired)

log = logging.getLogger(__name__)

SIMULATE = {"palpation": simulate_palpation, "scanning": simulate_scanning, "scanning_paired": simulate_scanning_paired,
            "respiratory": simulate_respiratory, "needle": simulate_needle}
KINDS = tuple(SIMULATE)  # the simulated kinds (an imported "clip" is not one)
GENERATOR_NAME = "usflow.sim"
SEED_STRIDE = 100003  # simulator seeds per data seed
FRESH_TEST_SEED_BASE = 1_000_000_000  # simulator seeds from here on are reserved for the fresh test set


def split_counts(n_sequences: int, fractions: dict[str, float]) -> dict[str, int]:
    """Sequences per split (splits are by sequence = location, never by frame); every split gets ≥ 1."""
    if n_sequences < len(fractions):
        raise ValueError(f"n_sequences={n_sequences}: need at least one sequence per split ({', '.join(fractions)})")
    total = sum(fractions.values())
    counts = {name: max(1, int(round(n_sequences * f / total))) for name, f in fractions.items()}
    first = next(iter(counts))
    counts[first] += n_sequences - sum(counts.values())  # the first split (train) absorbs rounding
    if counts[first] < 1:
        raise ValueError(f"n_sequences={n_sequences} is too small for split fractions {fractions}")
    return counts


def sequence_seeds(seed: int, n_sequences: int) -> range:
    """Simulator seeds of a dataset's sequences; refuses a ``seed`` that would reach the reserved range."""
    if not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed={seed!r}: expected a non-negative int")
    seeds = range(seed * SEED_STRIDE, seed * SEED_STRIDE + n_sequences)
    if seeds.stop > FRESH_TEST_SEED_BASE:
        largest = (FRESH_TEST_SEED_BASE - n_sequences) // SEED_STRIDE
        raise ValueError(
            f"seed={seed}: its simulator seeds reach the fresh test set's reserved range "
            f"(≥ {FRESH_TEST_SEED_BASE}); expected seed ≤ {largest} for n_sequences={n_sequences}"
        )
    return seeds


def fresh_test_seeds(n_locations: int) -> range:
    """Simulator seeds of the fresh test set's locations (the reserved range; one set for every data seed)."""
    if not isinstance(n_locations, Integral) or isinstance(n_locations, bool) or n_locations < 1:
        raise ValueError(f"n_locations={n_locations!r}: expected an int ≥ 1")
    return range(FRESH_TEST_SEED_BASE, FRESH_TEST_SEED_BASE + n_locations)


def default_dataset_name(*, kind: str = "palpation", n_sequences: int = 30, image_size: int = 256, seed: int = 0, **_) -> str:
    """Folder name of a default dataset (:func:`generate_dataset` kwargs; the others do not enter it)."""
    return f"phantom_v{SIMULATOR_VERSION}_{kind}_n{n_sequences}_{image_size}px_seed{seed}"


def fresh_test_set_name(*, kind: str = "palpation", n_locations: int = 24, image_size: int = 256, **_) -> str:
    """Folder name of a default fresh test set (:func:`generate_fresh_test_set` kwargs; no data seed: it is
    the same for all)."""
    return f"phantom_v{SIMULATOR_VERSION}_{kind}_fresh_test_n{n_locations}_{image_size}px"


@dataclasses.dataclass(frozen=True)
class _Plan:
    """What to simulate: ``sequences`` as (split, folder name, simulator seed), and what dataset.json records."""

    kind: str
    image_size: int
    sequence_kwargs: dict
    sequences: list[tuple[str, str, int]]
    record: dict  # generator entries that identify the dataset (checked when a default folder is reused)


def generate_dataset(
    out_dir: str | Path,
    *,
    kind: str = "palpation",
    n_sequences: int = 30,
    image_size: int = 256,
    seed: int = 0,
    splits: dict[str, float] | None = None,
    sequence_kwargs: dict | None = None,
    reuse: bool = False,
    progress: bool = True,
    workers: int = 1,
) -> Path:
    """Simulate ``n_sequences`` locations of data seed ``seed`` and write them under ``out_dir``.

    Sequence ``i`` uses simulator seed ``seed * SEED_STRIDE + i`` (one anatomy per location), so the dataset
    is reproducible from ``seed``; seeds that would reach ``FRESH_TEST_SEED_BASE`` are refused. ``splits``:
    fractions by split name (default ``{"train": 0.7, "val": 0.3}``: the benchmark's test split is the fresh
    test set, :func:`generate_fresh_test_set`; a ``"test"`` fraction adds one of this seed's locations).
    ``out_dir`` must not exist or be empty: nothing is overwritten. With ``reuse``, a dataset already in
    ``out_dir`` is returned if its dataset.json records this very dataset (simulator version, kind, seed,
    splits, sequence kwargs, image size), else refused. ``workers``: processes simulating locations side by side
    (each location depends on its seed alone, so the files are the same for any number). Returns ``out_dir``.
    """
    counts = split_counts(n_sequences, splits or {"train": 0.7, "val": 0.3})
    seeds = sequence_seeds(seed, n_sequences)
    split_of = [split for split, n in counts.items() for _ in range(n)]
    plan = _Plan(
        kind=kind,
        image_size=image_size,
        sequence_kwargs=sequence_kwargs or {},
        sequences=[(split, f"{kind}_{i:04d}", s) for i, (split, s) in enumerate(zip(split_of, seeds))],
        record={"seed": seed, "n_sequences": n_sequences, "splits": counts, "seed_range": [seeds.start, seeds.stop]},
    )
    return _write_or_reuse(Path(out_dir), plan, reuse=reuse, progress=progress, workers=workers)


def generate_fresh_test_set(
    out_dir: str | Path,
    *,
    kind: str = "palpation",
    n_locations: int = 24,
    image_size: int = 256,
    sequence_kwargs: dict | None = None,
    reuse: bool = False,
    progress: bool = True,
    workers: int = 1,
) -> Path:
    """Simulate the fresh test set: ``n_locations`` reserved locations in a single ``test`` split.

    Location ``i`` uses simulator seed ``FRESH_TEST_SEED_BASE + i``, a range no train/val dataset can use,
    so the set is the same for every data seed: the benchmark's one test set. It is for reporting only;
    no choice (hyper-parameters, checkpoints, stages) may be made on it: those are made on validation.
    dataset.json records ``"role": "fresh_test"`` and ``"seed_range"`` ``[start, stop)``. ``out_dir``, ``reuse``
    and ``workers`` as in :func:`generate_dataset`. Returns ``out_dir``.
    """
    seeds = fresh_test_seeds(n_locations)
    plan = _Plan(
        kind=kind,
        image_size=image_size,
        sequence_kwargs=sequence_kwargs or {},
        sequences=[("test", f"{kind}_fresh_{i:04d}", s) for i, s in enumerate(seeds)],
        record={"role": "fresh_test", "n_locations": n_locations, "splits": {"test": n_locations},
                "seed_range": [seeds.start, seeds.stop]},
    )
    return _write_or_reuse(Path(out_dir), plan, reuse=reuse, progress=progress, workers=workers)


def is_simulated(info: DatasetInfo) -> bool:
    """Whether a dataset was written by this generator (as opposed to real or other data)."""
    return isinstance(info.generator, dict) and info.generator.get("name") == GENERATOR_NAME


def recorded_simulator_version(info: DatasetInfo) -> int | None:
    """The simulator version a generated dataset records (``None``: written before versions were recorded)."""
    return (info.generator or {}).get("simulator_version")


def _generator(plan: _Plan, config: PhantomConfig) -> dict:
    """dataset.json's ``generator`` entry for ``plan``."""
    return {
        "name": GENERATOR_NAME,
        "simulator_version": SIMULATOR_VERSION,
        "kind": plan.kind,
        **plan.record,
        "sequence_kwargs": plan.sequence_kwargs,
        "config": dataclasses.asdict(config),
    }


def _write_or_reuse(out_dir: Path, plan: _Plan, *, reuse: bool, progress: bool, workers: int = 1) -> Path:
    if plan.kind not in KINDS:
        raise ValueError(f"kind={plan.kind!r}: expected one of {', '.join(KINDS)}")
    if reuse and (out_dir / "dataset.json").is_file():
        _check_reusable(out_dir, plan)
        return out_dir
    require_new_folder(out_dir)  # before the log line below (the write checks again)
    if reuse:
        log.info("no dataset at %s: simulating %d %s locations (first use)", out_dir, len(plan.sequences), plan.kind)
    return _write(out_dir, plan, progress=progress, workers=workers)


def _write_force_sequence(seq_dir: Path, sequence, attributes: dict | None = None) -> None:
    """A palpation or scan (:class:`usflow.sim.SimSequence`): frames, forces, poses, masks and flows."""
    frames = sequence.frames
    write_sequence(
        seq_dir,
        [f.image for f in frames],
        [float(f.force_n) for f in frames],
        time_s=[float(f.time_s) for f in frames],
        probe_x_mm=[float(f.probe_x_mm) for f in frames],
        masks=[f.mask for f in frames],
        flows=[f.flow for f in frames],
        attributes=attributes,
    )


def _write_paired_sweep(seq_dir: Path, positions: list) -> None:
    """A sweep at several forces (:func:`usflow.sim.simulate_scanning_paired`): one force sequence per probe
    position, ``<name>_p<k>``, with the location and position in its sequence.json."""
    for k, position in enumerate(positions):
        _write_force_sequence(seq_dir.with_name(f"{seq_dir.name}_p{k:02d}"), position,
                              {"kind": position.kind, "location": seq_dir.name, "seed": int(position.seed), "position": k})


def _write_video_sequence(seq_dir: Path, sequence) -> None:
    """A force-free video (respiratory or needle): frames, times, flows (NaN where undefined), the needle's
    tips and shafts, masks when the frames have them, and the sequence's facts in sequence.json."""
    frames = sequence.frames
    needle = sequence.kind == "needle"
    write_sequence(
        seq_dir,
        [f.image for f in frames],
        None,
        time_s=[float(f.time_s) for f in frames],
        masks=[f.mask for f in frames] if all(f.mask is not None for f in frames) else None,
        flows=[f.flow for f in frames],
        needle_tips=sequence.tips if needle else None,
        needle_shafts=sequence.shafts if needle else None,
        attributes=sequence_attributes(sequence),
    )


def sequence_attributes(sequence) -> dict:
    """sequence.json of a simulated video: the facts an evaluation compares with (the true breathing rate, the
    needle's curvature class) and the simulator seed."""
    if sequence.kind == "respiratory":
        facts = {"rate_bpm": sequence.rate_bpm, "frame_rate_hz": sequence.frame_rate_hz, "view": sequence.view,
                 "pleura_depth_px": sequence.pleura_depth_px}
    else:
        facts = {"curvature": sequence.curvature, "radius_mm": sequence.radius_mm, "angle_deg": sequence.angle_deg,
                 "frame_rate_hz": sequence.frame_rate_hz}
    return {"kind": sequence.kind, "seed": int(sequence.seed),
            **{k: (float(v) if isinstance(v, (int, float)) else v) for k, v in facts.items()}}


WRITE = {"palpation": _write_force_sequence, "scanning": _write_force_sequence, "scanning_paired": _write_paired_sweep,
         "respiratory": _write_video_sequence, "needle": _write_video_sequence}  # kind → how its simulation is written


def _check_reusable(root: Path, plan: _Plan) -> None:
    """Refuse (one line) a dataset in ``root`` that is not the one ``plan`` would write; never delete it."""
    info = read_dataset_info(root)
    recorded = info.generator if isinstance(info.generator, dict) else {}
    expected = _generator(plan, PhantomConfig(image_size=plan.image_size))
    expected.pop("config")  # the simulator version stands for the simulator's parameters
    for key, value in {**expected, "image_size": [plan.image_size] * 2}.items():
        have = list(info.image_size) if key == "image_size" else recorded.get(key)
        if json.loads(json.dumps(have)) != json.loads(json.dumps(value)):
            raise FileExistsError(
                f"{root}: its dataset.json records {key}={have!r}, this default needs {key}={value!r}; "
                "move the folder away or choose another (it is never reused or deleted)"
            )


def _write(out_dir: Path, plan: _Plan, *, progress: bool, workers: int = 1) -> Path:
    """Simulate ``plan`` into ``out_dir`` atomically (:func:`~usflow.data.format.new_dataset_folder`: an interrupted
    run never leaves a half dataset that looks whole), ``workers`` locations at a time."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected a number of processes >= 1, got {workers!r}")
    config = PhantomConfig(image_size=plan.image_size)
    info = DatasetInfo((plan.image_size, plan.image_size), config.pixel_spacing_mm, _generator(plan, config), kind=plan.kind)
    with new_dataset_folder(out_dir) as partial:
        write_dataset_info(partial, info)
        jobs = [(plan.kind, partial / split / name, seed, config, plan.sequence_kwargs) for split, name, seed in plan.sequences]
        bar = tqdm(total=len(jobs), desc=f"simulating {out_dir.name}", unit="seq", disable=not progress)
        if workers == 1:
            for job in jobs:
                _simulate_and_write(*job)
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=_one_thread) as pool:
                for done in as_completed([pool.submit(_simulate_and_write, *job) for job in jobs]):
                    done.result()
                    bar.update()
        bar.close()
    log.info("wrote %d %s sequences (%s) to %s", len(plan.sequences), plan.kind, plan.record["splits"], out_dir)
    return out_dir


def _simulate_and_write(kind: str, seq_dir: Path, seed: int, config: PhantomConfig, sequence_kwargs: dict) -> None:
    """One location: simulated from its seed and written to ``seq_dir`` (a worker process's job)."""
    WRITE[kind](seq_dir, SIMULATE[kind](seed, config, **sequence_kwargs))


def _one_thread() -> None:
    """A worker process computes with one thread: the processes, not their threads, share the cores."""
    import torch

    torch.set_num_threads(1)
