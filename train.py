"""Entry point: `python train.py [overrides]` (Hydra; configs/train.yaml). The logic is in usflow.cli.train."""

import os

import hydra
from omegaconf import DictConfig

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="train")
def main(cfg: DictConfig):
    from usflow.cli.train import train

    metrics = train(cfg)
    return metrics.get(cfg.get("optimized_metric"))  # the value Hydra sweepers optimise


if __name__ == "__main__":
    main()
