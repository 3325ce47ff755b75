"""``usflow``: one command for the project's entry points — ``usflow train ...`` runs ``python train.py ...`` of
the repository usflow is installed from (``pip install -e .``), with the same Hydra overrides and ``--help``."""

from __future__ import annotations

import os
import runpy
import sys
from pathlib import Path

__all__ = ["COMMANDS", "repository_root", "main"]

# command → (the repository's entry-point script, what it does)
COMMANDS = {
    "train": ("train.py", "fit a model (a recipe of stages or one job), test it, write its table: configs/train.yaml"),
    "eval": ("eval.py", "the thesis's tables: registration, respiratory, needle, synthesis, segmentation, "
                        "registration_unlabeled: configs/eval.yaml"),
    "generate": ("generate.py", "simulate a phantom dataset, the fresh test set, or synthetic images at new forces: "
                                "configs/generate.yaml"),
    "import": ("import.py", "a DICOM cine loop or a video (and a force log) into the dataset format: configs/import.yaml"),
    "scan": ("scan.py", "robot scanning on the kinematic mock: configs/scan.yaml"),
}


def repository_root() -> Path:
    """The checkout the entry-point scripts live in: ``$USFLOW_ROOT``, else the one this package is installed from."""
    return Path(os.environ.get("USFLOW_ROOT") or Path(__file__).resolve().parents[3])


def usage() -> str:
    lines = ["usage: usflow COMMAND [Hydra overrides ...]   (usflow COMMAND --help: its options)", "", "commands:"]
    lines += [f"  {name:<9} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "e.g. usflow train model=uraft loss=fa_cyclic;  usflow eval task=segmentation segmentation.runs=DIR"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run ``argv[0]``'s script with the rest of ``argv`` as its command line; the usage for none or ``--help``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"usflow: unknown command {name!r}; expected one of {', '.join(COMMANDS)} (usflow --help)", file=sys.stderr)
        return 2
    script = repository_root() / COMMANDS[name][0]
    if not script.is_file():
        print(f"usflow {name}: {script} not found; usflow runs the scripts of a repository checkout "
              "(pip install -e . there, or set USFLOW_ROOT)", file=sys.stderr)
        return 2
    sys.argv = [str(script), *rest]
    runpy.run_path(str(script), run_name="__main__")
    return 0


if __name__ == "__main__":
    sys.exit(main())
