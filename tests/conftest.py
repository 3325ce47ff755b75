"""Shared fixtures: a tiny dataset in the usflow format with exact ground truth (no simulator needed),
registrars written as weights files, and the bench/ scripts run in-process."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.data.format import DatasetInfo, write_dataset_info, write_sequence
from usflow.eval.known_motion import smooth_warp
from usflow.flow import warp
from usflow.registration import save_registrar as write_registrar

BENCH = Path(__file__).resolve().parents[1] / "bench"
REPO_DATA = BENCH.parent / "data"

if "PYTEST_XDIST_WORKER_COUNT" in os.environ:  # pytest -n N (make test): the cores shared among the N workers
    import cv2

    _threads = max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))
    torch.set_num_threads(_threads)
    cv2.setNumThreads(_threads)
    os.environ["OMP_NUM_THREADS"] = str(_threads)  # and the processes the tests start
TINY_SIZE = 64
TINY_FORCES = [2.0, 4.0, 6.0, 8.0, 10.0, 12.0]


def save_registrar(net: torch.nn.Module, path) -> str:
    """A registrar ``net`` (with its ``config``) as a usflow weights file (:func:`usflow.registration.save_registrar`)."""
    return str(write_registrar(net, path))


def smooth_field(size: int, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    """A smooth random displacement field ``(size, size, 2)`` with max |component| ``amplitude`` px."""
    return smooth_warp((size, size), rng, amplitude)


def write_tiny_dataset(root, *, n_sequences: int = 4, size: int = TINY_SIZE, seed: int = 0):
    """Sequences whose frame k is the reference warped by ``(force_k - 2) / 10 ·`` a smooth field."""
    rng = np.random.default_rng(seed)
    write_dataset_info(root, DatasetInfo(image_size=(size, size), pixel_spacing_mm=0.2, generator={"name": "tests"}))
    splits = ["train"] * (n_sequences - 2) + ["val", "test"]
    yy, xx = np.mgrid[0:size, 0:size]
    for i, split in enumerate(splits):
        reference = gaussian_filter(rng.random((size, size)), 1.5)
        reference = (reference - reference.min()) / np.ptp(reference)
        disk = ((yy - size / 2) ** 2 + (xx - size / 2) ** 2 < (size / 5) ** 2).astype(np.uint8)
        field = smooth_field(size, rng, amplitude=3.0)
        flows = [field * (f - TINY_FORCES[0]) / 10.0 for f in TINY_FORCES]
        images = [np.clip(warp(reference, u) * 255, 0, 255).round().astype(np.uint8) for u in flows]
        masks = [warp(disk, u, mode="nearest") for u in flows]
        write_sequence(
            root / split / f"seq_{i:02d}",
            images,
            TINY_FORCES,
            time_s=[0.1 * k for k in range(len(TINY_FORCES))],
            masks=masks,
            flows=flows,
        )
    return root


@pytest.fixture(autouse=True, scope="session")
def no_simulation_into_the_repositorys_data():
    """The suite never simulates a dataset into the repository's ``data/`` (the 256 px phantom default and its
    fresh test set take minutes): a test that would, e.g. by leaving out ``data.root``, fails there instead."""
    import usflow.data.generate as generate

    write = generate._write

    def refuse_repo_data(out_dir, *args, **kwargs):
        if Path(out_dir).resolve().is_relative_to(REPO_DATA.resolve()):
            raise RuntimeError(f"a test simulated {out_dir} into the repository's data/: give it data.root (tiny data)")
        return write(out_dir, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(generate, "_write", refuse_repo_data)
        yield


@pytest.fixture
def tiny_dataset(tmp_path):
    return write_tiny_dataset(tmp_path / "tiny")


def bench_script(name: str, monkeypatch):
    """``bench/<name>.py`` loaded as a module, and ``run(*argv)`` calling its ``main()`` with that command line."""
    monkeypatch.syspath_prepend(str(BENCH))  # as when run as a script: its sibling modules import
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)  # as importlib's recipe: dataclasses look it up
    spec.loader.exec_module(module)

    def run(*argv):
        monkeypatch.setattr(sys, "argv", [f"{name}.py", *argv])
        module.main()

    run.module = module
    return run
