"""Entry point: `python generate.py [overrides]` (Hydra; configs/generate.yaml). The logic is in usflow.cli.generate."""

import os

import hydra
from omegaconf import DictConfig

from usflow.cli.entry import entry_point

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="generate")
@entry_point
def main(cfg: DictConfig):
    from usflow.cli.generate import generate

    return generate(cfg)


if __name__ == "__main__":
    main()
