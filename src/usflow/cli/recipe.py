"""Training recipes: a model trained in stages, each stage one ``train.py`` job started from the previous one.

``configs/recipes/<name>.yaml`` lists the stages: a name (its output folder under the job's output folder), the
overrides that make its config (usually an experiment), where the next stage takes its weights from, and the
seconds per training step measured on this project's 2-core machine (the estimate printed before anything runs).
The user's own command-line overrides apply to the stages marked ``takes_user_overrides`` (the last stage when
none is marked); the others get only those that name the data or the seed (:data:`PASSED_TO_EVERY_STAGE`), so
that ``loss=cyclic`` changes the fine-tuning, not the pre-training. A stage whose ``last.ckpt`` has reached its
step count is skipped; one interrupted is resumed from it: rerunning the same command with the same
``paths.output_dir`` continues where it stopped.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml
from omegaconf import DictConfig, open_dict

from usflow.cli.common import compose_config, log
from usflow.registration import export_weights

# overrides of the user's command line that reach every stage, not only the last
PASSED_TO_EVERY_STAGE = ("seed=", "data.root=", "data.default_root=", "paths.data_dir=", "trainer.accelerator=", "trainer.devices=")
# model choice → the recipe `recipe: auto` runs for it (configs/recipes/<name>.yaml)
RECIPES = {"uraft": "uraft", "flownet": "flownet", "phyugen": "phyugen", "unet": "unet"}
# group choices that pick what runs; a recipe decides these itself
RECIPE_CHOICES = ("model=", "experiment=", "recipe=")


@dataclass(frozen=True)
class Stage:
    """One stage: ``overrides`` compose its config; its weights start the next stage through ``hands_on``
    (``model.net.pretrained`` = this stage's ``checkpoints/<checkpoint>``), and the last stage's ``checkpoint`` is
    what the recipe makes (:func:`product_checkpoint`). ``seconds_per_step_by_loss`` replaces
    ``seconds_per_step`` when the stage's composed ``loss.kind`` is one of its keys (the cyclic losses register
    each pair twice). The user's command-line overrides reach the stages with ``takes_user_overrides`` (the last
    stage when no stage has it), e.g. every stage that trains with the chosen loss. ``seed_offset`` is added to the
    command's seed for this stage alone (a stage whose shipped run was another of its seeds than the earlier stages').
    ``test_num_iters``: the update iterations the last stage's network is exported with (:func:`export_product`;
    ``None``: as trained)."""

    name: str
    overrides: tuple[str, ...]
    seconds_per_step: float
    setup_minutes: float = 0.0
    seconds_per_step_by_loss: dict[str, float] = field(default_factory=dict)
    checkpoint: str = "last.ckpt"
    hands_on: str = "model.net.pretrained"
    takes_user_overrides: bool = False
    seed_offset: int = 0
    test_num_iters: int | None = None


def recipe_file(name: str, config_dir: str | Path) -> Path:
    """A recipe given by name (``<config_dir>/recipes/<name>.yaml``) or as a path to a ``.yaml`` file."""
    return Path(name) if name.endswith(".yaml") else Path(config_dir) / "recipes" / f"{name}.yaml"


def load_recipe(path: str | Path) -> list[Stage]:
    """The stages of a recipe file; one line naming the file and the problem otherwise.

    A recipe with ``base: <name>`` is that recipe's stages with its ``overrides`` appended to every stage (e.g.
    another network trained the same way), per stage name its own ``seconds_per_step``, and its own ``stages``
    inserted after the base's stage ``insert_after`` (e.g. a longer pre-training)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"recipe {path}: no such file (recipes are configs/recipes/<name>.yaml)")
    raw = yaml.safe_load(path.read_text()) or {}
    if "base" in raw:
        return _derived_stages(path, raw)
    stages = raw.get("stages")
    if not isinstance(stages, list) or not stages:
        raise ValueError(f"recipe {path}: expected a non-empty list under 'stages' (or a 'base' recipe)")
    return _stage_list(path, stages)


def _derived_stages(path: Path, raw: dict) -> list[Stage]:
    """The stages of ``raw["base"]`` (a recipe beside ``path``) with ``raw["stages"]`` inserted after the stage
    named ``raw["insert_after"]``, ``raw["overrides"]`` appended to each and ``raw["seconds_per_step"][stage name]``
    replacing a stage's time per step."""
    extra, timing = raw.get("overrides") or [], raw.get("seconds_per_step") or {}
    if not isinstance(extra, list) or not isinstance(timing, dict):
        raise ValueError(f"recipe {path}: 'overrides' must be a list and 'seconds_per_step' a mapping by stage name")
    stages = load_recipe(recipe_file(str(raw["base"]), path.parent.parent))
    if "stages" in raw or "insert_after" in raw:
        names = [stage.name for stage in stages]
        if raw.get("insert_after") not in names or not isinstance(raw.get("stages"), list):
            raise ValueError(f"recipe {path}: 'stages' (a list) go after 'insert_after', one of the stages of "
                             f"{raw['base']!r}: {names}; got {raw.get('insert_after')!r}")
        at = names.index(raw["insert_after"]) + 1
        stages = stages[:at] + _stage_list(path, raw["stages"]) + stages[at:]
    unknown = sorted(set(timing) - {stage.name for stage in stages})
    if unknown:
        raise ValueError(f"recipe {path}: seconds_per_step names {unknown[0]!r}, not a stage of {raw['base']!r}")
    return [dataclasses.replace(stage, overrides=stage.overrides + tuple(extra),
                                seconds_per_step=float(timing.get(stage.name, stage.seconds_per_step))) for stage in stages]


def _stage_list(path: Path, entries: list) -> list[Stage]:
    """``entries`` (a recipe file's ``stages``) as stages; one line naming ``path`` and the problem otherwise."""
    try:
        stages = [Stage(**{**entry, "overrides": tuple(entry["overrides"])}) for entry in entries]
    except (TypeError, KeyError) as error:
        raise ValueError(f"recipe {path}: each stage needs name, overrides and seconds_per_step ({error})") from None
    if not all(isinstance(stage.seconds_per_step_by_loss, dict) for stage in stages):
        raise ValueError(f"recipe {path}: seconds_per_step_by_loss must be a mapping by loss kind, e.g. {{cyclic: 6.5}}")
    if not all(isinstance(stage.takes_user_overrides, bool) for stage in stages):
        raise ValueError(f"recipe {path}: takes_user_overrides must be true or false")
    if not all(type(stage.seed_offset) is int for stage in stages):
        raise ValueError(f"recipe {path}: seed_offset must be a whole number")
    if not all(stage.test_num_iters is None or (type(stage.test_num_iters) is int and stage.test_num_iters >= 1)
               for stage in stages):
        raise ValueError(f"recipe {path}: test_num_iters must be a whole number >= 1")
    return stages


def recipe_name(cfg: DictConfig, choices: dict) -> str | None:
    """The recipe a job runs: ``cfg.recipe`` by name; ``auto`` (the default) picks the model's own recipe
    (:data:`RECIPES`) for a model chosen without an experiment, and none otherwise; ``null``: none (this job alone)."""
    name = cfg.get("recipe")
    if name == "auto":
        return RECIPES.get(choices.get("model")) if choices.get("experiment") is None else None
    return name


def passed_to_every_stage(overrides: list[str]) -> list[str]:
    """Of a command line's ``overrides``, those that reach every stage, not only the last: the data and the seed
    (:data:`PASSED_TO_EVERY_STAGE`)."""
    return [o for o in overrides if o.startswith(PASSED_TO_EVERY_STAGE)]


def stage_configs(config_dir: str | Path, stages: list[Stage], user_overrides: list[str], output_dir: str | Path) -> list[DictConfig]:
    """Each stage's composed config, writing to ``<output_dir>/<stage name>`` and starting from the previous
    stage's checkpoint."""
    own = [o for o in user_overrides if not o.startswith((*RECIPE_CHOICES, "paths.output_dir=", "ckpt_path="))]
    takers = _user_override_stages(stages)
    configs, previous = [], None
    for i, stage in enumerate(stages):
        passed = own if i in takers else passed_to_every_stage(own)
        start = [f"{stages[i - 1].hands_on}={previous}"] if previous else []
        out = Path(output_dir) / stage.name
        overrides = [*stage.overrides, *start, *passed, "recipe=null"]
        config = compose_config(config_dir, "train", overrides, out)
        if stage.seed_offset:
            config = compose_config(config_dir, "train", [*overrides, f"seed={config.seed + stage.seed_offset}"], out)
        configs.append(config)
        previous = out / "checkpoints" / stage.checkpoint
    return configs


def _user_override_stages(stages: list[Stage]) -> set[int]:
    """The indices of the stages the user's command-line overrides reach: those with ``takes_user_overrides``, or
    the last stage when none has it."""
    return {i for i, stage in enumerate(stages) if stage.takes_user_overrides} or {len(stages) - 1}


def shared_stage_count(stages: list[Stage]) -> int:
    """How many leading stages see only the seed and the data of a command line (those before the first that takes
    the user's overrides): runs that differ in anything else can share them (:func:`link_earlier_stages`)."""
    return min(_user_override_stages(stages))


def product_checkpoint(stages: list[Stage], output_dir: str | Path) -> Path:
    """The checkpoint a recipe run in ``output_dir`` makes: its last stage's ``checkpoint``."""
    return Path(output_dir) / stages[-1].name / "checkpoints" / stages[-1].checkpoint


def export_product(stages: list[Stage], output_dir: str | Path, out_path: str | Path, name: str) -> Path:
    """Write the network a recipe run in ``output_dir`` makes (:func:`product_checkpoint`) alone, as a weights file
    named ``name``, with its last stage's ``test_num_iters``; refuses to overwrite ``out_path``."""
    return export_weights(product_checkpoint(stages, output_dir), out_path, name=name, num_iters=stages[-1].test_num_iters)


def estimate_minutes(stages: list[Stage], configs: list[DictConfig]) -> list[float]:
    """Minutes per stage on this project's 2-core machine: its steps × the seconds per step measured for its
    loss, plus set-up."""
    return [s.setup_minutes + _seconds_per_step(s, c) * int(c.trainer.max_steps) / 60 for s, c in zip(stages, configs)]


def _seconds_per_step(stage: Stage, cfg: DictConfig) -> float:
    """The stage's measured seconds per step for the loss its config ``cfg`` trains with."""
    kind = cfg.loss.get("kind") if cfg.get("loss") is not None else None
    return float(stage.seconds_per_step_by_loss.get(kind, stage.seconds_per_step))


def stage_state(cfg: DictConfig) -> str:
    """``"done"`` (its last.ckpt has reached ``trainer.max_steps``), ``"resume"`` (it exists, short of it) or ``"new"``."""
    last = Path(cfg.paths.output_dir) / "checkpoints" / "last.ckpt"
    if not last.is_file():
        return "new"
    step = torch.load(last, map_location="cpu", weights_only=False).get("global_step", 0)
    return "done" if step >= int(cfg.trainer.max_steps) else "resume"


def link_earlier_stages(stages: list[Stage], source_dir: str | Path, output_dir: str | Path) -> None:
    """Link each stage of ``output_dir`` before the first that takes the user's overrides to the same stage of
    ``source_dir``: those stages see only the seed and the data of a command line (:func:`stage_configs`), so runs
    that differ in anything else (e.g. the loss) train them once. A stage folder already in ``output_dir`` is left
    as it is."""
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    for stage in stages[:shared_stage_count(stages)]:
        link = output_dir / stage.name
        if not link.exists() and not link.is_symlink():
            link.symlink_to((Path(source_dir) / stage.name).resolve(), target_is_directory=True)


def run_recipe(name: str, stages: list[Stage], config_dir: str | Path, user_overrides: list[str], output_dir: str | Path,
               train) -> dict[str, float]:
    """Run ``stages`` in order with ``train`` (:func:`usflow.cli.train.train`), each composed from ``config_dir``'s
    train.yaml; the last stage run's metrics. Prints the plan and its time estimate first."""
    configs = stage_configs(config_dir, stages, user_overrides, output_dir)
    minutes = estimate_minutes(stages, configs)
    states = [stage_state(cfg) for cfg in configs]  # a stage's state depends only on its own folder
    print(f"recipe {name}: {len(stages)} stages, about {sum(minutes):.0f} min on 2 CPU threads (measured here; a GPU: bench/gpu_uraft.py)")
    for stage, cfg, m, state in zip(stages, configs, minutes, states):
        print(f"  {stage.name}: {cfg.trainer.max_steps} steps, ~{m:.0f} min -> {cfg.paths.output_dir} ({state})")
    metrics: dict[str, float] = {}
    for stage, cfg, state in zip(stages, configs, states):
        if state == "done":
            log.info("recipe %s: stage %s already finished in %s, skipped", name, stage.name, cfg.paths.output_dir)
            continue
        if state == "resume":
            with open_dict(cfg):
                cfg.ckpt_path = str(Path(cfg.paths.output_dir) / "checkpoints" / "last.ckpt")
        metrics = train(cfg)
    print(f"recipe {name}: the trained network is {product_checkpoint(stages, output_dir)}")
    return metrics
