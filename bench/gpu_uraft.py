"""U-RAFT's recipe on one GPU, for every loss and seed, then its registration table: the one script a GPU session runs.

    python bench/gpu_uraft.py --out DIR [--recipe uraft] [--losses us cyclic fa_cyclic] [--seeds 1 2 3] [--steps-scale K]
        [--steps STAGE=N ...] [--batch B] [--crop PX] [--workers W] [--precision bf16-mixed]
        [--methods identity mean_field ...] [--cpu] [--train OVERRIDE ...] [--eval OVERRIDE ...]

For each seed and loss it runs the stages of ``python train.py model=uraft loss=<loss> seed=<seed>``
(``configs/recipes/uraft.yaml``: pre-training on generated textures, more of it with fluid regions, fine-tuning
with the loss, distillation and known-motion pairs; ``--recipe uraft_long``: 2400 more pre-training steps) into
``DIR/<loss>_seed<k>/<stage>``. The stages before the
fine-tuning do not depend on the loss (the recipe passes them only the seed and the data): the first loss trains
them, the other losses' folders link to them. Every stage is resumed from its ``last.ckpt``, and a finished one is
skipped, so rerunning the command continues where it stopped (:mod:`usflow.cli.recipe`); a folder whose table is
written holds a finished schedule and is refused.

What a GPU changes is the length: ``--steps-scale K`` multiplies every stage's step count, ``--steps
pretraining=20000`` sets one stage's; ``--batch``, ``--crop`` and ``--workers`` apply to every stage (default: the
recipe's batch and crop, no loader workers). ``--train`` overrides reach the fine-tuning, and those naming the data or
the seed every stage, as on ``train.py``'s command line. Each run's network is exported as ``<run>/uraft.pt`` (at
the recipe's test-time iterations), then one ``eval.py`` table of these networks, seeds merged per loss
(``uraft_<loss>_seed<k>``), beside ``--methods`` (the default leaves out Demons: SimpleITK is
not on the GPU machine), on the fresh test set. Writes ``DIR/eval/`` (registration.md,
registration_differences.md) and ``DIR/schedule.md`` (what ran, its steps and minutes).

Mixed precision: the network runs in ``--precision`` (bfloat16 autocast by default); the similarity losses
always compute in float32 (``usflow.losses.similarity``), where bfloat16 would cancel SSIM's variances.

On the device machine (``/work/.library/device``): the phantom default is simulated on first use (about two
minutes); Hydra, OmegaConf and pytorch-msssim travel as wheels::

    python3 -m pip download --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \\
        --platform manylinux2014_x86_64 -d .whl hydra-core==1.3.2 omegaconf==2.3.0 antlr4-python3-runtime==4.9.3 \\
        pytorch-msssim==1.0.0
    # in the run's command: pip install --no-index --no-deps --target /tmp/site .whl/*.whl; export
    # PYTHONPATH=/tmp/site:src; python bench/gpu_uraft.py --out $OUT/run --steps-scale 4 --batch 16 --workers 8

``--cpu`` runs the same on the CPU (the tests' smoke run: few steps, tiny data via ``--train data.root=...``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("USFLOW_ROOT", str(ROOT))
CONFIGS = ROOT / "configs"
DEFAULT_METHODS = ("identity", "mean_field", "farneback_by_epe", "dis_by_epe", "dis_by_criterion",
                   "classical_chain_by_epe", "classical_chain_by_criterion")


def trainer_overrides(args) -> list[str]:
    """The trainer of every stage and of the table: the CPU, or the GPU at ``--precision``."""
    return ["trainer=cpu"] if args.cpu else ["trainer=gpu", f"trainer.precision={args.precision}"]


def stage_steps(args, stages, base_steps: list[int]) -> list[int]:
    """Each stage's step count: ``--steps STAGE=N`` where given, else its recipe count × ``--steps-scale``."""
    named = dict(_stage_step(item, {s.name for s in stages}) for item in args.steps)
    return [named.get(s.name, max(1, round(n * args.steps_scale))) for s, n in zip(stages, base_steps)]


def _stage_step(item: str, names: set[str]) -> tuple[str, int]:
    name, _, steps = item.partition("=")
    if name not in names or not steps.isdigit() or int(steps) < 1:
        raise SystemExit(f"--steps {item}: expected STAGE=N with STAGE one of {', '.join(sorted(names))} and N >= 1")
    return name, int(steps)


def gpu_stages(args, stages, steps: list[int]):
    """The recipe's stages with what this script changes appended to each: the trainer, the step count ``steps``
    (:func:`stage_steps`; and a validation every quarter of it), batch, crop, loader workers, and a CSV logger
    (no TensorBoard there)."""
    common = [*trainer_overrides(args), "logger=csv", f"data.num_workers={args.workers}",
              *([f"data.batch_size={args.batch}"] if args.batch else []), *([f"data.train_crop={args.crop}"] if args.crop else [])]
    return [dataclasses.replace(stage, overrides=(*stage.overrides, *common, f"trainer.max_steps={n}",
                                                  f"trainer.val_check_interval={max(1, n // 4)}"))
            for stage, n in zip(stages, steps)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder (runs inside it are resumed, never deleted)")
    parser.add_argument("--recipe", default="uraft", help="the recipe: configs/recipes/<name>.yaml (uraft, uraft_long) or a path")
    parser.add_argument("--losses", nargs="+", default=["us", "cyclic", "fa_cyclic"], choices=["us", "cyclic", "fa_cyclic"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--steps-scale", type=float, default=1.0, help="every stage's step count × this (1: the recipe's)")
    parser.add_argument("--steps", nargs="*", default=[], metavar="STAGE=N", help="one stage's step count, e.g. pretraining=20000")
    parser.add_argument("--batch", type=int, default=None, help="batch size of every stage (default: the recipe's)")
    parser.add_argument("--crop", type=int, default=None, help="training crop side of every stage, px (default: the recipe's)")
    parser.add_argument("--workers", type=int, default=0, help="data loader workers (the textures are drawn on the CPU)")
    parser.add_argument("--precision", default="bf16-mixed", help="Lightning precision of the network on the GPU")
    parser.add_argument("--methods", nargs="*", default=list(DEFAULT_METHODS), help="eval.py rows beside the networks")
    parser.add_argument("--cpu", action="store_true", help="run on the CPU (smoke runs)")
    parser.add_argument("--train", nargs="*", default=[], metavar="OVERRIDE", help="train.py overrides (as on its command line)")
    parser.add_argument("--eval", nargs="*", default=[], metavar="OVERRIDE", help="more eval.py overrides")
    args = parser.parse_args()
    if args.steps_scale <= 0 or (args.batch is not None and args.batch < 1) or args.workers < 0:
        parser.error(f"--steps-scale, --batch, --workers: expected > 0, >= 1, >= 0, got {args.steps_scale}, {args.batch}, {args.workers}")

    from usflow.cli.common import compose_config
    from usflow.cli.evaluate import evaluate
    from usflow.cli.recipe import (export_product, link_earlier_stages, load_recipe, recipe_file, run_recipe,
                                   shared_stage_count, stage_configs)
    from usflow.cli.train import train

    try:
        recipe = load_recipe(recipe_file(args.recipe, CONFIGS))
    except (FileNotFoundError, ValueError) as error:
        parser.error(f"--recipe {args.recipe}: {error}")
    out = Path(args.out)
    if (out / "eval" / "registration.md").is_file():
        parser.error(f"--out {out}: holds a finished schedule ({out / 'eval' / 'registration.md'}); choose a new folder")
    out.mkdir(parents=True, exist_ok=True)
    base_steps = [int(c.trainer.max_steps) for c in stage_configs(CONFIGS, recipe, args.train, out / "plan")]
    counts = stage_steps(args, recipe, base_steps)
    stages = gpu_stages(args, recipe, counts)
    log = ["| run | steps per stage | minutes |", "|---|---|---|"]
    steps = " + ".join(f"{s.name} {n}" for s, n in zip(stages, counts))
    own = ", ".join(s.name for s in stages[shared_stage_count(stages):])  # trained again for each loss
    checkpoints, names = [], []
    for seed in args.seeds:
        for loss in args.losses:
            run_dir = out / f"{loss}_seed{seed}"
            if loss != args.losses[0]:
                link_earlier_stages(stages, out / f"{args.losses[0]}_seed{seed}", run_dir)
            start = time.perf_counter()
            run_recipe(args.recipe, stages, CONFIGS, [f"loss={loss}", f"seed={seed}", *args.train], run_dir, train)
            weights, name = run_dir / "uraft.pt", f"uraft_{loss}_seed{seed}"  # the network alone, as it would ship
            checkpoints.append(weights if weights.is_file() else export_product(stages, run_dir, weights, name))
            names.append(name)
            log.append(f"| {run_dir.name} | {steps if loss == args.losses[0] else f'{own} (the rest linked)'} "
                       f"| {(time.perf_counter() - start) / 60:.1f} |")
            (out / "schedule.md").write_text("\n".join(log) + "\n")
    eval_cfg = compose_config(CONFIGS, "eval", [], out / "eval")
    dropped = [f"~methods.{m}" for m in eval_cfg.methods if m not in args.methods]
    start = time.perf_counter()
    overrides = [*dropped, *trainer_overrides(args), "callbacks=none", f"ckpt_path=[{','.join(map(str, checkpoints))}]",
                 f"ckpt_names=[{','.join(names)}]", *args.eval]
    evaluate(compose_config(CONFIGS, "eval", overrides, out / "eval"))
    log.append(f"| eval | | {(time.perf_counter() - start) / 60:.1f} |")
    (out / "schedule.md").write_text("\n".join(log) + "\n")
    print((out / "schedule.md").read_text())


if __name__ == "__main__":
    main()
