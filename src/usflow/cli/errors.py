"""How the entry points end on a user's mistake or an interruption: one line (in the console and in the run's
log file) and an exit status, not a traceback. ``USFLOW_TRACEBACK=1`` shows the traceback too."""

from __future__ import annotations

import functools
import logging
import os
import shlex
import sys

log = logging.getLogger("usflow")

# what a user's input raises: a wrong value, a missing or an existing file (DatasetFormatError is a ValueError)
USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, NotADirectoryError)


def resume_command(argv: list[str]) -> str:
    """The command line that resumes the interrupted run: the same overrides with ``ckpt_path=last``."""
    kept = [a for a in argv[1:] if not a.startswith("ckpt_path=")]
    return shlex.join(["python", os.path.basename(argv[0]), *kept, "ckpt_path=last"])


def report_user_errors(main):
    """Wrap an entry point's Hydra task function (under ``@hydra.main``): a user error is logged as one line and
    exits with status 1; a training stopped by Ctrl-C or SIGTERM logs where its checkpoint is and how to resume,
    and exits with 128 + the signal number."""

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        from usflow.tasks.checkpointing import TrainingInterrupted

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


__all__ = ["USER_ERRORS", "report_user_errors", "resume_command"]
