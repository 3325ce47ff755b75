"""Result tables: per-pair values → one row per (method, pair set), written as Markdown and CSV."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

# column → (header, format); metrics a method/dataset lacks are left blank
REGISTRATION_COLUMNS = {
    "ssim": ("SSIM(I'_d, I_d)", "{:.3f}"),
    "f_ssim": ("F-SSIM", "{:.3f}"),
    "epe": ("EPE px", "{:.3f}"),
    "epe_vessel": ("EPE vessels px", "{:.3f}"),
    "vessel_iou": ("vessel IoU", "{:.3f}"),
    "folding_pct": ("folding %", "{:.2f}"),
    "ms_per_pair": ("ms/pair", "{:.1f}"),
}


def summarise(method: str, results: dict[str, dict[str, list[float]]]) -> list[dict]:
    """``results[pair_set][metric]`` per-pair lists → rows ``{method, pair_set, n_pairs, <metric>: mean}``."""
    rows = []
    for pair_set, values in results.items():
        row = {"method": method, "pair_set": pair_set, "n_pairs": len(next(iter(values.values()), []))}
        for key, v in values.items():
            arr = np.asarray(v, dtype=float)
            row[key] = float(np.nanmean(arr)) if np.isfinite(arr).any() else float("nan")
        rows.append(row)
    return rows


def write_tables(rows: list[dict], out_dir: str | Path, stem: str, columns: dict = REGISTRATION_COLUMNS) -> tuple[Path, Path]:
    """Write ``<stem>.md`` (sorted by pair set, then method) and ``<stem>.csv``; return both paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = sorted(rows, key=lambda r: (r["pair_set"], r["method"]))
    present = [c for c in columns if any(c in r for r in rows)]
    csv_path = out_dir / f"{stem}.csv"
    with open(csv_path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["method", "pair_set", "n_pairs", *present])
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r.get(k, "") for k in writer.fieldnames})
    header = ["method", "pairs", "n", *[columns[c][0] for c in present]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [r["method"], r["pair_set"], str(r["n_pairs"])]
        cells += [_fmt(r.get(c), columns[c][1]) for c in present]
        lines.append("| " + " | ".join(cells) + " |")
    md_path = out_dir / f"{stem}.md"
    md_path.write_text("\n".join(lines) + "\n")
    return md_path, csv_path


def _fmt(value, fmt: str) -> str:
    return "" if value is None or (isinstance(value, float) and np.isnan(value)) else fmt.format(value)
