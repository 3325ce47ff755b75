"""Entry point: `python scan.py [controller=...] [surface=...] [trajectory=...] [-m ...]` (Hydra;
configs/scan.yaml). The logic is in usflow.robot.experiment."""

import os

import hydra
from omegaconf import DictConfig

from usflow.cli.entry import entry_point

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="scan")
@entry_point
def main(cfg: DictConfig) -> float:
    from usflow.robot.experiment import run_experiment

    return run_experiment(cfg)["runs"]["controller"]["zncc_mean"]  # the value Hydra sweepers optimise


if __name__ == "__main__":
    main()
