"""Statistics over locations on inputs with known answers; the table rows built from them."""

import math

import numpy as np
import pytest

from usflow.eval.statistics import (
    epe_statistics,
    location_means,
    location_spread,
    merge_seeds,
    paired_bootstrap_difference,
)
from usflow.eval.tables import DIFFERENCE_COLUMNS, difference_rows, summarise, write_tables


def test_location_means_group_pairs_by_sequence_and_ignore_nan():
    means = location_means([1.0, 3.0, float("nan"), 2.0, float("nan")], ["b", "b", "b", "a", "c"])
    assert list(means) == ["a", "b", "c"] and means["a"] == 2.0 and means["b"] == 2.0 and math.isnan(means["c"])
    with pytest.raises(ValueError, match="sequences: expected one name per value"):
        location_means([1.0, 2.0], ["a"])


def test_spread_median_iqr_and_worst():
    spread = location_spread({"a": 4.0, "b": 1.0, "c": 10.0, "d": 3.0, "e": 2.0})
    assert spread == {"median": 3.0, "q25": 2.0, "q75": 4.0, "worst": 10.0}


def test_epe_statistics_in_px_mm_and_over_locations():
    values = {"epe": [1.0, 3.0, 2.0, 10.0, 4.0, 4.0], "sequence": ["a", "a", "b", "c", "d", "d"]}
    stats = epe_statistics(values, pixel_spacing_mm=0.2)
    assert stats["epe"] == 4.0 and stats["epe_mm"] == pytest.approx(0.8) and stats["n_locations"] == 4
    # per-location means a 2, b 2, c 10, d 4: the mean over pairs (4.0) is not the median location (3.0)
    assert stats["epe_location_median"] == 3.0 and stats["epe_location_worst"] == 10.0
    assert stats["epe_location_q25"] == 2.0 and stats["epe_location_q75"] == 5.5
    assert "epe_mm" not in epe_statistics(values)
    with pytest.raises(ValueError, match="values: expected per-pair lists with 'sequence'"):
        epe_statistics({"epe": [1.0]})


def _paired_sample(n: int, difference: float, seed: int = 1) -> tuple[dict, dict]:
    """Two methods on ``n`` locations: locations differ a lot (σ 2 px), the methods by ``difference`` ± 0.1."""
    rng = np.random.default_rng(seed)
    location = rng.normal(5.0, 2.0, n)
    a = location + difference + rng.normal(0.0, 0.1, n)
    b = location + rng.normal(0.0, 0.1, n)
    names = [f"seq_{i:02d}" for i in range(n)]
    return dict(zip(names, a)), dict(zip(names, b))


def test_bootstrap_interval_contains_the_true_difference_and_excludes_zero():
    a, b = _paired_sample(12, difference=-0.5)  # a is the better method (lower error)
    diff = paired_bootstrap_difference(a, b, n_resamples=2000)
    assert diff["n_locations"] == 12 and diff["low"] < -0.5 < diff["high"] < 0.0
    assert diff["difference"] == pytest.approx(np.mean([a[k] - b[k] for k in a]))
    # unpaired, the location spread (σ 2) would swamp 0.5 px; paired, the interval is narrow
    assert diff["high"] - diff["low"] < 0.3


def test_bootstrap_pairs_by_name_and_refuses_other_locations():
    a, b = _paired_sample(6, difference=1.0)
    shuffled = dict(reversed(list(b.items())))
    assert paired_bootstrap_difference(a, shuffled, n_resamples=500) == paired_bootstrap_difference(a, b, n_resamples=500)
    b.pop("seq_03")
    b["seq_99"] = 1.0
    with pytest.raises(ValueError, match=r"a, b: expected the same locations, got \['seq_03', 'seq_99'\]"):
        paired_bootstrap_difference(a, b)
    one = paired_bootstrap_difference({"x": 2.0}, {"x": 1.5})
    assert one["difference"] == 0.5 and math.isnan(one["low"]) and math.isnan(one["high"])


def test_merge_seeds_gives_mean_and_std_over_seeds():
    rows = [
        {"method": "uraft_seed1", "pair_set": "p", "n_pairs": 4, "n_locations": 2, "epe": 1.0},
        {"method": "dis", "pair_set": "p", "n_pairs": 4, "n_locations": 2, "epe": 5.0},
        {"method": "uraft_seed2", "pair_set": "p", "n_pairs": 4, "n_locations": 2, "epe": 3.0},
        {"method": "other seed=7", "pair_set": "p", "n_pairs": 4, "n_locations": 2, "epe": 9.0},
    ]
    merged = merge_seeds(rows)
    assert [r["method"] for r in merged] == ["uraft", "dis", "other seed=7"]  # a seed alone stays as it is
    assert merged[0]["n_seeds"] == 2 and merged[0]["epe"] == 2.0 and merged[0]["epe_std"] == pytest.approx(math.sqrt(2))
    assert merged[0]["n_pairs"] == 4 and "n_pairs_std" not in merged[0]
    rows[2]["n_pairs"] = 5
    with pytest.raises(ValueError, match="seeds of 'uraft' were tested on different pairs"):
        merge_seeds(rows)


def _results(offset: float) -> dict:
    """Per-pair results of one method on one pair set: 3 locations × 2 pairs."""
    epe = [1.0, 2.0, 4.0, 4.5, 7.0, 8.5]
    return {"pairs_2N_10N": {"epe": [e + offset for e in epe], "ssim": [0.5] * 6,
                             "sequence": ["s0", "s0", "s1", "s1", "s2", "s2"]}}


def test_tables_carry_location_spread_seed_spread_and_differences(tmp_path):
    rows = [row for seed, offset in ((1, 0.0), (2, 1.0))
            for row in summarise(f"dis_seed{seed}", _results(offset), pixel_spacing_mm=0.1)]
    assert rows[0]["n_pairs"] == 6 and rows[0]["epe_location_median"] == 4.25 and rows[0]["epe_mm"] == pytest.approx(0.45)
    md, csv = write_tables(merge_seeds(rows), tmp_path, "registration")
    text = md.read_text()
    assert "| dis (2 seeds) | pairs_2N_10N | 6 | 3 |" in text and "5.000 ± 0.707" in text and "EPE mm" in text
    assert "epe_std" in csv.read_text().splitlines()[0]

    results = {"dis_full_resolution": _results(0.0), "identity": _results(3.0)}
    diff = difference_rows(results, "dis_full_resolution")
    assert len(diff) == 1 and diff[0]["method"] == "identity" and diff[0]["epe_difference"] == pytest.approx(3.0)
    assert diff[0]["n_locations"] == 3 and diff[0]["epe_difference_low"] == pytest.approx(3.0)
    md, _ = write_tables(diff, tmp_path, "registration_differences", DIFFERENCE_COLUMNS)
    assert "| identity | pairs_2N_10N | 6 | dis_full_resolution | 3 | +3.000 | +3.000 | +3.000 |" in md.read_text()
    with pytest.raises(ValueError, match="reference: expected one of the methods"):
        difference_rows(results, "raft")
