"""Result tables: per-pair values → one row per (method, pair set), written as Markdown and CSV.

Rows carry the means over pairs, the per-location spread of EPE (:mod:`usflow.eval.statistics`) and,
merged over training seeds, ``<metric>_std`` and ``n_seeds``, shown as "mean ± std".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from usflow.eval.statistics import epe_statistics, location_means, nan_mean, paired_bootstrap_difference
from usflow.result_files import write_csv_atomic, write_text_atomic

# column → (header, format); metrics a method/dataset lacks are left blank
REGISTRATION_COLUMNS = {
    "n_locations": ("locations", "{}"),
    "ssim": ("SSIM(I'_d, I_d)", "{:.3f}"),
    "f_ssim": ("F-SSIM", "{:.3f}"),
    "epe": ("EPE px", "{:.3f}"),
    "epe_mm": ("EPE mm", "{:.3f}"),
    "epe_location_median": ("EPE px: location median", "{:.3f}"),
    "epe_location_q25": ("location q25", "{:.3f}"),
    "epe_location_q75": ("location q75", "{:.3f}"),
    "epe_location_worst": ("worst location", "{:.3f}"),
    "epe_vessel": ("EPE vessels px", "{:.3f}"),
    "vessel_iou": ("vessel IoU", "{:.3f}"),
    "folding_pct": ("folding %", "{:.2f}"),
    "ms_per_pair": ("ms/pair", "{:.1f}"),
}
# paired-bootstrap differences of EPE against a reference method (:func:`difference_rows`)
DIFFERENCE_COLUMNS = {
    "reference": ("reference", "{}"),
    "n_locations": ("locations", "{}"),
    "epe_difference": ("ΔEPE px, mean of locations", "{:+.3f}"),
    "epe_difference_low": ("95 % CI low", "{:+.3f}"),
    "epe_difference_high": ("95 % CI high", "{:+.3f}"),
}


def summarise(
    method: str, results: dict[str, dict[str, list]], *, pixel_spacing_mm: float | None = None
) -> list[dict]:
    """``results[pair_set][metric]`` per-pair lists → rows ``{method, pair_set, n_pairs, <metric>: mean}``;
    with per-pair ``sequence`` names and ``epe``, also EPE's per-location spread and (with the dataset's
    ``pixel_spacing_mm``) ``epe_mm`` (:func:`usflow.eval.statistics.epe_statistics`)."""
    rows = []
    for pair_set, values in results.items():
        row = {"method": method, "pair_set": pair_set, "n_pairs": len(next(iter(values.values()), []))}
        for key, v in values.items():
            if key != "sequence":
                row[key] = nan_mean(v)
        if "epe" in values and "sequence" in values:
            row.update(epe_statistics(values, pixel_spacing_mm))
        rows.append(row)
    return rows


def difference_rows(results: Mapping[str, Mapping[str, Mapping[str, Sequence]]], reference: str) -> list[dict]:
    """EPE of every method minus ``reference``'s, per pair set, over locations (paired bootstrap).

    ``results[method][pair_set][metric]``: per-pair lists with ``epe`` and ``sequence``. Rows carry
    ``reference``, ``n_locations``, ``epe_difference`` (negative: the method is better) and its interval
    ``epe_difference_low`` / ``_high`` (95 %, :func:`usflow.eval.statistics.paired_bootstrap_difference`).
    """
    if reference not in results:
        raise ValueError(f"reference: expected one of the methods {sorted(results)}, got {reference!r}")
    rows = []
    for method, by_set in results.items():
        for pair_set, values in by_set.items():
            if method == reference or pair_set not in results[reference] or "epe" not in values:
                continue
            ref = results[reference][pair_set]
            diff = paired_bootstrap_difference(
                location_means(values["epe"], values["sequence"]), location_means(ref["epe"], ref["sequence"])
            )
            rows.append({
                "method": method, "pair_set": pair_set, "n_pairs": len(values["epe"]), "reference": reference,
                "n_locations": diff["n_locations"], "epe_difference": diff["difference"],
                "epe_difference_low": diff["low"], "epe_difference_high": diff["high"],
            })
    return rows


def write_tables(rows: list[dict], out_dir: str | Path, stem: str, columns: dict = REGISTRATION_COLUMNS) -> tuple[Path, Path]:
    """Write ``<stem>.md`` (sorted by pair set, then method) and ``<stem>.csv``, atomically and never over an
    existing file; return both paths."""
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: (r["pair_set"], r["method"]))
    present = [c for c in columns if any(c in r for r in rows)]
    with_std = {c for c in present if any(f"{c}_std" in r for r in rows)}
    seeds = ["n_seeds"] if any("n_seeds" in r for r in rows) else []
    fields = ["method", "pair_set", "n_pairs", *seeds,
              *[f for c in present for f in ((c, f"{c}_std") if c in with_std else (c,))]]
    csv_path = write_csv_atomic(out_dir / f"{stem}.csv", fields, [[r.get(k, "") for k in fields] for r in rows])
    header = ["method", "pairs", "n", *[columns[c][0] for c in present]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        method = f"{r['method']} ({r['n_seeds']} seeds)" if "n_seeds" in r else r["method"]
        cells = [method, r["pair_set"], str(r["n_pairs"])]
        cells += [_cell(r, c, columns[c][1]) for c in present]
        lines.append("| " + " | ".join(cells) + " |")
    md_path = write_text_atomic(out_dir / f"{stem}.md", "\n".join(lines) + "\n")
    return md_path, csv_path


def _cell(row: dict, column: str, fmt: str) -> str:
    """A Markdown cell: the value, with "± std" when the row was merged over seeds."""
    value = format_cell(row.get(column), fmt)
    std = format_cell(row.get(f"{column}_std"), fmt)
    return f"{value} ± {std}" if value and std else value


def format_cell(value, fmt: str) -> str:
    """``value`` formatted by ``fmt``; empty for a missing (None) or NaN value."""
    return "" if value is None or (isinstance(value, float) and np.isnan(value)) else fmt.format(value)
