"""The result of a ``train.py -m`` sweep: every job's ``optimized_metric``, best first, in
``<sweep dir>/sweep_summary.md``, and the best setting printed.

Each job leaves ``sweep_result.json`` in its own folder (so a launcher that runs jobs elsewhere works too); the
summary is collected from those when the multirun ends. ``optimized_mode`` (max or min) says which end is best.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig

from usflow.result_files import write_text_atomic

log = logging.getLogger("usflow")

RESULT_FILE = "sweep_result.json"
SUMMARY_FILE = "sweep_summary.md"


class SweepSummary(Callback):
    """Hydra callback: each job's value of ``optimized_metric``, then the sweep's table and best setting."""

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs) -> None:
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        ok = job_return.status == JobStatus.COMPLETED and isinstance(job_return.return_value, (int, float))
        record = {"job": int(config.hydra.job.num), "overrides": list(config.hydra.overrides.task),
                  "metric": config.get("optimized_metric"), "mode": config.get("optimized_mode", "max"),
                  "value": float(job_return.return_value) if ok else None}
        write_text_atomic(Path(config.hydra.runtime.output_dir) / RESULT_FILE, json.dumps(record), overwrite=True)

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        records = [json.loads(p.read_text()) for p in sorted(sweep_dir.glob(f"*/{RESULT_FILE}"))]
        if not records:
            return
        text, best = summary_table(records)
        path = write_text_atomic(sweep_dir / SUMMARY_FILE, text, overwrite=True)
        if best is not None:
            log.info("sweep: best %s = %.4g with %s (all jobs: %s)", best["metric"], best["value"],
                     " ".join(best["overrides"]) or "the defaults", path)


def summary_table(records: list[dict]) -> tuple[str, dict | None]:
    """A Markdown table of the jobs, best first (failed jobs last), and the best job's record (``None``: none
    finished with a value)."""
    finished = [r for r in records if r["value"] is not None and math.isfinite(r["value"])]
    mode = records[0]["mode"]
    finished.sort(key=lambda r: -r["value"] if mode == "max" else r["value"])
    failed = [r for r in records if r not in finished]
    metric = records[0]["metric"]
    lines = [f"| job | {metric} ({mode} is best) | overrides |", "|---|---|---|"]
    lines += [f"| {r['job']} | {r['value']:.4g} | {' '.join(r['overrides'])} |" for r in finished]
    lines += [f"| {r['job']} | failed | {' '.join(r['overrides'])} |" for r in failed]
    return "\n".join(lines) + "\n", (finished[0] if finished else None)
