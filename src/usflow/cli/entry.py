"""What every entry point (train, eval, generate, import, scan) does around its Hydra task function: library logs
through Hydra's handlers only (once on the console, and in the run's log file), without Lightning's advertising;
a user's mistake or an interruption ends in one line and an exit status, not a traceback
(``USFLOW_TRACEBACK=1`` shows the traceback too)."""

from __future__ import annotations

import functools
import logging
import os
import shlex
import sys
import warnings

log = logging.getLogger("usflow")

# what a user's input raises: a wrong value, a missing or an existing file (DatasetFormatError is a ValueError)
USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, NotADirectoryError)


def resume_command(argv: list[str]) -> str:
    """The command line that resumes the interrupted run: the same overrides with ``ckpt_path=last``."""
    kept = [a for a in argv[1:] if not a.startswith("ckpt_path=")]
    return shlex.join(["python", os.path.basename(argv[0]), *kept, "ckpt_path=last"])


# loggers that libraries give handlers of their own (so that, with Hydra's, each line printed twice)
LIBRARY_LOGGERS = ("lightning", "lightning.pytorch", "lightning.fabric", "pytorch_lightning", "lightning_fabric")


def _not_a_tip(record: logging.LogRecord) -> bool:
    return "💡 Tip:" not in record.getMessage()


def route_library_logs() -> None:
    """Lightning's log lines through Hydra's handlers only, its tips dropped, and two of its warnings silenced: torch's
    pytree API (an internal deprecation users cannot act on) and "checkpoint directory exists" (a new run never
    writes into another run's folder, usflow.cli.run_folders, so it only fires when a run resumes in its own)."""
    for name in LIBRARY_LOGGERS:
        logger = logging.getLogger(name)
        logger.handlers.clear()
        logger.propagate = True
    logging.getLogger("lightning.pytorch.utilities.rank_zero").addFilter(_not_a_tip)
    warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\)", category=Warning)


def entry_point(main):
    """Wrap an entry point's Hydra task function (under ``@hydra.main``): :func:`route_library_logs`; a user error
    is logged as one line and exits with status 1; a training stopped by Ctrl-C or SIGTERM logs where its checkpoint
    is and how to resume, and exits with 128 + the signal number."""

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        from usflow.tasks.checkpointing import TrainingInterrupted

        route_library_logs()
        try:
            return main(*args, **kwargs)
        except TrainingInterrupted as stop:
            log.warning("%s; resume with: %s", stop, resume_command(sys.argv))
            sys.exit(128 + stop.signum)
        except USER_ERRORS as error:
            if os.environ.get("USFLOW_TRACEBACK"):
                raise
            log.error("%s: %s", type(error).__name__, error)
            sys.exit(1)

    return wrapped


__all__ = ["USER_ERRORS", "entry_point", "route_library_logs", "resume_command"]
