"""Label-free registration metrics (usflow.eval.unlabeled) and eval.py task=registration_unlabeled on a tiny clip."""

import csv
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.baselines import FarnebackRegistrar
from usflow.baselines.base import IdentityRegistrar
from usflow.cli.common import compose_config
from usflow.cli.evaluate import evaluate
from usflow.cli.unlabeled import evaluate_unlabeled, load_sequence
from usflow.data.format import DatasetInfo, read_dataset, write_dataset_info, write_sequence
from usflow.eval.unlabeled import evaluate_unlabeled_sequence, mean_motion, photometric_gains

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
SIZE, BAND, SHIFT = 64, 8, (1, 1)  # frames px, excluded border band px, (dx, dy) px per frame
OFFSETS = [0, 1, 2, 3, 3, 4, 5, 6, 7]  # texture offset of each frame, in shifts: frame 4 duplicates frame 3
CHAIN = 4  # windows 0 → 4 and 4 → 8


def _region() -> np.ndarray:
    region = np.zeros((SIZE, SIZE), bool)
    region[BAND:-BAND, BAND:-BAND] = True
    return region


def _clip(offsets=OFFSETS, seed=0) -> list[np.ndarray]:
    """uint8 frames of a smooth texture, frame k showing it moved by ``offsets[k]`` shifts, so that each next frame
    is the previous one backward-warped by the constant flow SHIFT; the band outside the region holds new noise in
    every frame (a duplicate frame repeats it)."""
    rng = np.random.default_rng(seed)
    texture = gaussian_filter(rng.standard_normal((SIZE + 32, SIZE + 32)), 2.0)
    texture = (texture - texture.min()) / np.ptp(texture) * 255
    frames, garbage = [], {}
    for k in offsets:
        frame = texture[k * SHIFT[1] : k * SHIFT[1] + SIZE, k * SHIFT[0] : k * SHIFT[0] + SIZE].copy()
        garbage.setdefault(k, rng.uniform(0, 255, (SIZE, SIZE)))
        frame[~_region()] = garbage[k][~_region()]
        frames.append(frame.round().astype(np.uint8))
    return frames


def _tensor(frames) -> torch.Tensor:
    return torch.from_numpy(np.stack(frames).astype(np.float32) / 255.0)[:, None]


@pytest.fixture(scope="module")
def clip_root(tmp_path_factory) -> Path:
    """A clip dataset: test/scan_a (the clip with its region), test/scan_b (4 frames, no region: shorter than a window)."""
    root = tmp_path_factory.mktemp("clip") / "clip"
    write_dataset_info(root, DatasetInfo(image_size=(SIZE, SIZE), pixel_spacing_mm=0.1,
                                         generator={"name": "usflow.import", "source": "scan.dcm"}, kind="clip"))
    write_sequence(root / "test" / "scan_a", _clip(), None, time_s=[0.05 * i for i in range(len(OFFSETS))],
                   region=_region())
    write_sequence(root / "test" / "scan_b", _clip([0, 1, 2, 3], seed=1), None, time_s=[0.0, 0.05, 0.1, 0.15])
    return root


def test_identity_scores_zero_everywhere():
    values = evaluate_unlabeled_sequence(IdentityRegistrar(), _tensor(_clip()), torch.from_numpy(_region()),
                                         chain_length=CHAIN)
    assert len(values["ncc_gain"]) == len(OFFSETS) - 1 and len(values["drift_px"]) == 2
    assert values["identical_px"] == [0.0]  # exactly one identical pair
    for key in ("ncc_gain", "ssim_gain", "fb_error_px", "folding_pct", "drift_px"):
        assert np.allclose(values[key], 0.0, atol=1e-6), key


def test_farneback_recovers_the_shift():
    values = evaluate_unlabeled_sequence(FarnebackRegistrar(), _tensor(_clip()), torch.from_numpy(_region()),
                                         chain_length=CHAIN)
    shifted = [t for t in range(len(OFFSETS) - 1) if OFFSETS[t] != OFFSETS[t + 1]]
    assert min(values["ncc_gain"][t] for t in shifted) > 0.05
    assert min(values["ssim_gain"][t] for t in shifted) > 0.05
    assert max(values["fb_error_px"]) < 0.3
    assert len(values["identical_px"]) == 1 and values["identical_px"][0] < 0.1
    # windows 0 → 4 and 4 → 8 move 3 and 4 shifts (4.2 and 5.7 px): chaining 4 flows ends within a fraction of that
    assert len(values["drift_px"]) == 2 and max(values["drift_px"]) < 1.0
    assert all(ms > 0 for ms in values["ms_per_pair"])


def test_the_region_leaves_the_band_out():
    a, b = _tensor(_clip([0, 1]))
    region = torch.from_numpy(_region())[None]
    c = torch.where(region, b, torch.rand_like(b))  # b with other noise in the band
    flow = torch.tensor(SHIFT, dtype=torch.float32).view(1, 2, 1, 1).expand(1, 2, SIZE, SIZE)
    masked = [float(photometric_gains(a[None], d[None], flow, region)["ncc_gain"]) for d in (b, c)]
    whole = [float(photometric_gains(a[None], d[None], flow, torch.ones_like(region))["ncc_gain"]) for d in (b, c)]
    assert masked[0] == pytest.approx(masked[1], abs=1e-6) and masked[0] > 0.01  # the true flow gains
    assert abs(whole[0] - whole[1]) > 1e-3  # without the region the band's content counts
    garbage_flow = flow.clone()
    garbage_flow[:, :, ~region[0]] = 50.0
    assert float(mean_motion(garbage_flow, region)) == pytest.approx(np.hypot(*SHIFT), abs=1e-5)
    assert float(mean_motion(garbage_flow, torch.ones_like(region))) > 10


def test_eval_task_writes_the_table(clip_root, tmp_path):
    overrides = ["task=registration_unlabeled", f"data.root={clip_root}", "rows=[identity,dis]",
                 f"unlabeled.chain_length={CHAIN}"]
    rows = evaluate(compose_config(CONFIGS, "eval", overrides, tmp_path))
    by_key = {(r["method"], r["pair_set"]): r for r in rows}
    assert set(by_key) == {(m, s) for m in ("identity", "dis") for s in ("scan_a", "scan_b", "all")}
    assert by_key["identity", "all"]["n_pairs"] == len(OFFSETS) - 1 + 3
    assert by_key["identity", "all"]["n_identical"] == 1 and by_key["identity", "all"]["identical_px"] == 0.0
    assert by_key["dis", "scan_a"]["ncc_gain"] > 0.05 and by_key["dis", "scan_b"]["ncc_gain"] > 0.05
    assert by_key["dis", "scan_a"]["n_windows"] == 2 and by_key["dis", "scan_b"]["n_windows"] == 0
    with open(tmp_path / "registration_unlabeled.csv") as fh:
        table = {(r["method"], r["pair_set"]): r for r in csv.DictReader(fh)}
    assert table["dis", "scan_b"]["drift_px"] == "nan" and table["dis", "scan_b"]["identical_px"] == "nan"
    assert 0 < float(table["dis", "all"]["drift_px"]) < 1.0
    md = (tmp_path / "registration_unlabeled.md").read_text()
    assert "NCC gain" in md and "chain drift px" in md and md.count("| all |") == 2
    assert "| dis | scan_b | 3 |" in md and "| 0 |  | 0.00 |" in md  # no window: drift left blank


def test_image_size_resamples_frames_and_region(clip_root):
    frames, region = load_sequence(read_dataset(clip_root).split("test")[0], image_size=32)
    assert frames.shape == (len(OFFSETS), 1, 32, 32) and region.dtype == torch.bool
    assert region.sum() == (32 - 2 * (BAND // 2)) ** 2  # the band, 4 px at half size


def test_refusals(clip_root, tmp_path):
    with pytest.raises(ValueError, match=r"^data.root: task=registration_unlabeled needs a dataset folder"):
        evaluate_unlabeled(compose_config(CONFIGS, "eval", ["task=registration_unlabeled"], tmp_path))
    cfg = compose_config(CONFIGS, "eval", ["task=registration_unlabeled", f"data.root={clip_root}", "rows=[mean_field]"],
                         tmp_path)
    with pytest.raises(ValueError, match=r"^rows: 'mean_field' needs force_reference, force_deformed"):
        evaluate_unlabeled(cfg)
