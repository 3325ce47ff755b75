"""Entry point: `python train.py [overrides]` (Hydra; configs/train.yaml). The logic is in usflow.cli.train; a
recipe (several jobs in stages, e.g. `python train.py model=uraft loss=us`) in usflow.cli.recipe."""

import os

import hydra
from omegaconf import DictConfig

from usflow.cli import run_folders  # noqa: F401  (registers the run-folder resolvers of configs/hydra/train.yaml)
from usflow.cli.entry import entry_point

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="train")
@entry_point
def main(cfg: DictConfig):
    from hydra.core.hydra_config import HydraConfig

    from usflow.cli.recipe import load_recipe, recipe_file, recipe_name, run_recipe
    from usflow.cli.train import train

    runtime = HydraConfig.get()
    recipe = recipe_name(cfg, runtime.runtime.choices)
    if recipe:
        if cfg.get("ckpt_path") not in (None, "last"):
            raise ValueError(f"ckpt_path={cfg.ckpt_path}: a recipe resumes by its run folder: ckpt_path=last, "
                             "or its paths.output_dir=<run folder>")
        configs = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")
        stages = load_recipe(recipe_file(recipe, configs))
        metrics = run_recipe(recipe, stages, configs, list(runtime.overrides.task), cfg.paths.output_dir, train)
    else:
        metrics = train(cfg)
    return metrics.get(cfg.get("optimized_metric"))  # the value Hydra sweepers optimise


if __name__ == "__main__":
    main()
