"""The shipped network alone, ``weights/uraft.pt``, on real clinical frames: does it read motion, or a template?

On every crop of ``tests/fixtures/real_frames.npz`` (a copy of the shared clinical crops; never used for training
or for any choice): two identical copies and two copies with independent noise (σ = 2 grey levels) must give mean
|u| ≤ 0.1 px; a known (+2, −1) px shift and a smooth warp of up to 4 px must be recovered within 0.5 px
(:func:`usflow.eval.known_motion.known_motion_checks`). The registrar receives two tensors and is never told that
they are equal: with independent noise they are not.

The same checks gate the network run both ways (``eval.py``'s row ``uraft_inverse_consistent``,
:class:`usflow.inverse_consistent.InverseConsistent`), reported under its own name. The checks a registrar does not
pass yet are strict expected failures that name its numbers (docs/registration.md, "The shipped network" and "The
network run both ways"): they fail the suite as soon as they start passing, so the record cannot go stale.
"""

from pathlib import Path

import numpy as np
import pytest

from usflow.eval.known_motion import known_motion_checks
from usflow.inverse_consistent import InverseConsistent
from usflow.models.raft import RAFTRegistrar
from usflow.registration import load_registrar

ROOT = Path(__file__).resolve().parents[1]
WEIGHTS = ROOT / "weights" / "uraft.pt"
REAL_FRAMES = Path(__file__).parent / "fixtures" / "real_frames.npz"
LIMITS = {"identical_px": 0.1, "noisy_copies_px": 0.1, "shift_error_px": 0.5, "warp_error_px": 0.5}
GROUPS = {"zero motion": ("identical_px", "noisy_copies_px"), "known motion": ("shift_error_px", "warp_error_px")}
# measured on weights/uraft.pt (sha256 b6636af6…), px
NOT_YET = {
    ("uraft", "aloka_pelvis", "zero motion"): "identical 0.113, noisy copies 0.181",
    ("uraft", "aloka_pelvis", "known motion"): "shift 0.638, warp 0.660",
    ("uraft_inverse_consistent", "aloka_pelvis", "zero motion"): "noisy copies 0.139 (identical 0.001 passes)",
    ("uraft_inverse_consistent", "aloka_pelvis", "known motion"): "shift 0.705, warp 0.685",
}

with np.load(REAL_FRAMES) as _data:
    FRAMES = {name: _data[name] for name in _data.files}


@pytest.fixture(scope="module")
def checks():
    """Each registrar's checks on each crop: ``{registrar: {crop: {check: px}}}``."""
    net = load_registrar(WEIGHTS)
    assert isinstance(net, RAFTRegistrar)  # the network alone: no pipeline, no classical stage
    registrars = {"uraft": net, "uraft_inverse_consistent": InverseConsistent(registrar=net)}
    return {registrar: {name: known_motion_checks(run, frame) for name, frame in FRAMES.items()}
            for registrar, run in registrars.items()}


def _cases():
    for registrar in ("uraft", "uraft_inverse_consistent"):
        for name in sorted(FRAMES):
            for group in GROUPS:
                known = NOT_YET.get((registrar, name, group))
                reason = f"{registrar}, weights/uraft.pt: {known}"
                marks = [pytest.mark.xfail(strict=True, reason=reason)] if known else []
                case = f"{registrar}-{name}-{group.replace(' ', '_')}"
                yield pytest.param(registrar, name, group, marks=marks, id=case)


@pytest.mark.parametrize("registrar, name, group", list(_cases()))
def test_the_shipped_network_answers_known_motions_on_real_frames(checks, registrar, name, group):
    results = checks[registrar][name]
    failed = {k: round(results[k], 3) for k in GROUPS[group] if results[k] > LIMITS[k]}
    assert not failed, f"{registrar}, {name}: above {LIMITS}: {failed}"


def test_the_fixture_is_the_shared_clinical_crops():
    shared = ROOT.parent / "shared" / "data" / "real_frames.npz"
    if not shared.is_file():
        pytest.skip(f"{shared}: not on this machine (the copy in tests/fixtures is used)")
    with np.load(shared) as data:
        assert sorted(data.files) == sorted(FRAMES)
        assert all(np.array_equal(data[k], FRAMES[k]) for k in FRAMES)
