"""Statistics over test locations: per-location means, their spread, paired bootstrap differences, seeds.

A *location* is one test sequence (one phantom location; one scan site on real data). Pairs of one
location share their anatomy and are not independent, so spreads and confidence intervals are taken
over locations, not pairs. Per-pair values come as lists aligned with the pairs' ``sequence`` names, as in
:attr:`usflow.tasks.registration.RegistrationTask.test_results` ``[pair_set][metric]``.
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.stats import bootstrap

# a learnt method trained with several seeds is named `<name>_seed<k>` (or `<name> seed=<k>`, `<name>-seed-<k>`)
SEED_SUFFIX = re.compile(r"[_\- ]seed[_=\- ]?\d+$")
ROW_KEYS = ("method", "pair_set", "n_pairs", "n_locations")  # what identifies a row; the rest are metrics


def split_seed(name: str) -> tuple[str, str]:
    """``name`` → ``(name without its seed suffix, the suffix)``: ``"uraft_seed2"`` → ``("uraft", "_seed2")``;
    ``("uraft", "")`` for a name with none (:data:`SEED_SUFFIX`)."""
    seed = SEED_SUFFIX.search(name)
    return (name[:seed.start()], seed.group()) if seed else (name, "")


def location_means(values: Sequence[float], sequences: Sequence[str]) -> dict[str, float]:
    """Mean of per-pair ``values`` ``(N,)`` per location, ``sequences`` ``(N,)`` naming each pair's location
    → ``{name: mean}`` in name order (NaN values ignored; NaN for a location with none)."""
    if len(values) != len(sequences):
        raise ValueError(f"sequences: expected one name per value ({len(values)}), got {len(sequences)}")
    grouped = defaultdict(list)
    for value, name in zip(values, sequences):
        grouped[str(name)].append(float(value))
    return {name: nan_mean(grouped[name]) for name in sorted(grouped)}


def location_spread(means: Mapping[str, float]) -> dict[str, float]:
    """Spread of per-location means of an error (higher is worse): ``median``, quartiles ``q25`` / ``q75``
    (the inter-quartile range) and ``worst`` (the largest), NaN locations ignored."""
    arr = np.asarray(list(means.values()), dtype=float)
    if not np.isfinite(arr).any():
        return dict.fromkeys(("median", "q25", "q75", "worst"), float("nan"))
    q25, median, q75 = np.nanquantile(arr, [0.25, 0.5, 0.75])
    return {"median": float(median), "q25": float(q25), "q75": float(q75), "worst": float(np.nanmax(arr))}


def epe_statistics(values: Mapping[str, Sequence], pixel_spacing_mm: float | None = None) -> dict[str, float]:
    """One method's end-point error on one pair set, from per-pair lists ``values["epe"]`` (px) and
    ``values["sequence"]``: ``epe`` (mean over pairs, px), ``epe_mm`` (the same in mm, with the dataset's
    ``pixel_spacing_mm``), ``n_locations`` and, over per-location means (px), ``epe_location_median``,
    ``epe_location_q25``, ``epe_location_q75``, ``epe_location_worst``."""
    for key in ("epe", "sequence"):
        if key not in values:
            raise ValueError(f"values: expected per-pair lists with {key!r}, got keys {sorted(values)}")
    means = location_means(values["epe"], values["sequence"])
    out = {"epe": nan_mean(values["epe"]), "n_locations": len(means)}
    if pixel_spacing_mm is not None:
        out["epe_mm"] = out["epe"] * float(pixel_spacing_mm)
    out.update({f"epe_location_{k}": v for k, v in location_spread(means).items()})
    return out


def paired_bootstrap_difference(
    a: Mapping[str, float],
    b: Mapping[str, float],
    *,
    n_resamples: int = 10000,
    confidence: float = 0.95,
    seed: int = 0,
) -> dict[str, float]:
    """Mean over locations of ``a − b`` and its percentile-bootstrap interval, locations resampled in pairs.

    ``a``, ``b``: per-location means ``{sequence name: value}`` (:func:`location_means`) of two methods on
    the same locations. Returns ``difference``, ``low``, ``high`` (the ``confidence`` interval; NaN with
    fewer than 2 locations) and ``n_locations``. For errors, an interval below 0 means ``a`` is better.
    """
    if set(a) != set(b):
        raise ValueError(f"a, b: expected the same locations, got {sorted(set(a) ^ set(b))} in only one")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence: expected a level in (0, 1), got {confidence}")
    names = sorted(a)
    x, y = np.array([a[n] for n in names], dtype=float), np.array([b[n] for n in names], dtype=float)
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("a, b: expected a finite value at every location")
    out = {"difference": float(np.mean(x - y)) if names else float("nan"), "n_locations": len(names)}
    if len(names) < 2:
        return {**out, "low": float("nan"), "high": float("nan")}
    result = bootstrap(
        (x, y),
        lambda p, q, axis: np.mean(p - q, axis=axis),
        paired=True,
        vectorized=True,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return {**out, "low": float(result.confidence_interval.low), "high": float(result.confidence_interval.high)}


def merge_seeds(rows: Sequence[dict]) -> list[dict]:
    """Table rows with a learnt method at several training seeds → one row per method and pair set.

    Rows whose methods differ only by a :data:`SEED_SUFFIX` (``uraft_seed1``, ``uraft_seed2``) and share a
    pair set become one row named without it (``uraft``): ``n_seeds``, each metric's mean over seeds and
    its sample standard deviation ``<metric>_std``. Other rows, and a seed alone, pass unchanged; a merged
    row takes its first seed's place.
    """
    seeded: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for row in rows:
        method, seed = split_seed(row["method"])
        if seed:
            seeded[(method, row["pair_set"])].append(row)
    merged, done = [], set()
    for row in rows:
        method, seed = split_seed(row["method"])
        key = (method, row["pair_set"])
        group = seeded.get(key, [])
        if len(group) < 2 or not seed:
            merged.append(row)
        elif key not in done:
            done.add(key)
            merged.append(_seed_row(key[0], group))
    return merged


def _seed_row(method: str, group: list[dict]) -> dict:
    """One row of ``method`` from its rows at several seeds (same pair set)."""
    if len({r["n_pairs"] for r in group}) > 1:
        raise ValueError(f"rows: the seeds of {method!r} were tested on different pairs, n_pairs {[r['n_pairs'] for r in group]}")
    row = {k: group[0][k] for k in ROW_KEYS if k in group[0]}
    row.update(method=method, n_seeds=len(group))
    metrics = dict.fromkeys(k for r in group for k in r if k not in ROW_KEYS)
    for key in metrics:
        arr = np.array([r.get(key, np.nan) for r in group], dtype=float)
        row[key], row[f"{key}_std"] = float(arr.mean()), float(arr.std(ddof=1))
    return row


def nan_mean(values: Sequence[float]) -> float:
    """Mean of ``values`` ignoring NaN; NaN when none is finite (no warning)."""
    arr = np.asarray(values, dtype=float)
    return float(np.nanmean(arr)) if np.isfinite(arr).any() else float("nan")
