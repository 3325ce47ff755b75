"""Entry point: `python eval.py [overrides]` (Hydra; configs/eval.yaml). The logic is in usflow.cli.evaluate."""

import os

import hydra
from omegaconf import DictConfig

from usflow.cli.entry import entry_point

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="eval")
@entry_point
def main(cfg: DictConfig):
    from usflow.cli.evaluate import evaluate

    return evaluate(cfg)


if __name__ == "__main__":
    main()
