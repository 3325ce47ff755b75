"""U-RAFT's training schedule on one GPU, then its registration table: the one script a GPU session runs.

    python bench/gpu_uraft.py --out DIR [--losses us cyclic fa_cyclic] [--seeds 1 2 3] [--steps 4000]
        [--pretrain-steps 0] [--finetune-lr 1e-4] [--batch 16] [--crop 256] [--precision bf16-mixed]
        [--methods identity mean_field ...] [--cpu] [--train OVERRIDE ...] [--eval OVERRIDE ...]

For each loss and training seed: ``train.py experiment=uraft_phantom loss=<loss> seed=<seed>`` at the given
length, batch and crop (``--train`` adds Hydra overrides, e.g. ``data.known_motion={}
loss.known_motion_weight=0.2``, or ``experiment=uraft_distill``), resumed from its ``last.ckpt`` when a run folder
already holds one. With ``--pretrain-steps N``, each seed first pre-trains on generated textures
(``experiment=uraft_pretrain``, ``DIR/pretrain_seed<k>/``, at ``--crop``) and every run of that seed starts from its
``last.ckpt`` at ``--finetune-lr`` (docs/registration.md, "Pre-training on generated textures"). Then one
``eval.py`` table of every trained network beside ``--methods`` (the default leaves out Demons: SimpleITK is
not on the GPU machine) on the fresh test set. Writes ``DIR/<loss>_seed<k>/`` (checkpoints, logs), ``DIR/eval/``
(registration.md, registration_differences.md) and ``DIR/schedule.md`` (what ran and how long).

Mixed precision: the network runs in ``--precision`` (bfloat16 autocast by default); the similarity losses
always compute in float32 (``usflow.losses.similarity``), where bfloat16 would cancel SSIM's variances.

On the device machine (``/work/.library/device``): the phantom default is simulated on first use (about two
minutes); Hydra, OmegaConf and pytorch-msssim travel as wheels::

    python3 -m pip download --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \\
        --platform manylinux2014_x86_64 -d .whl hydra-core==1.3.2 omegaconf==2.3.0 antlr4-python3-runtime==4.9.3 \\
        pytorch-msssim==1.0.0
    # in the run's command: pip install --no-index --no-deps --target /tmp/site .whl/*.whl; export
    # PYTHONPATH=/tmp/site:src; python bench/gpu_uraft.py --out $OUT/run

``--cpu`` runs the same on the CPU (the tests' smoke run: few steps, tiny data via ``--train data.root=...``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("USFLOW_ROOT", str(ROOT))
DEFAULT_METHODS = ("identity", "mean_field", "farneback_by_epe", "dis_by_epe", "dis_by_criterion",
                   "classical_chain_by_epe", "classical_chain_by_criterion")


def trainer_overrides(args) -> list[str]:
    """The trainer of every run and of the table: the CPU, or the GPU at ``--precision``."""
    return ["trainer=cpu"] if args.cpu else ["trainer=gpu", f"trainer.precision={args.precision}"]


def _run_overrides(args, experiment: str, seed: int, steps: int, name: str, run_dir: Path) -> list[str]:
    """What every training of the schedule shares: experiment, seed, trainer, length, batch, crop and name;
    resumed from the run folder's ``last.ckpt`` when there is one."""
    last = run_dir / "checkpoints" / "last.ckpt"
    return [
        f"experiment={experiment}", f"seed={seed}", *trainer_overrides(args), f"trainer.max_steps={steps}",
        f"trainer.val_check_interval={max(1, steps // 4)}", f"data.batch_size={args.batch}", f"data.train_crop={args.crop}",
        f"model.name={name}", "test=false", "logger=csv", *([f"ckpt_path={last}"] if last.is_file() else []),
    ]


def pretrain_overrides(args, seed: int, run_dir: Path) -> list[str]:
    """train.py's overrides for one seed's pre-training on generated textures (``experiment=uraft_pretrain``):
    of ``--train``, only those naming the data location reach it (validation runs on the dataset's pairs), as
    in U-RAFT's recipe (:func:`usflow.cli.recipe.passed_to_every_stage`; the seed is the schedule's own)."""
    from usflow.cli.recipe import passed_to_every_stage

    passed = [o for o in passed_to_every_stage(args.train) if not o.startswith("seed=")]
    return [*_run_overrides(args, "uraft_pretrain", seed, args.pretrain_steps, f"raft_textures_seed{seed}", run_dir), *passed]


def train_overrides(args, loss: str, seed: int, run_dir: Path, pretrained: Path | None = None) -> list[str]:
    """train.py's overrides for one run of the schedule, from ``pretrained`` (a pre-training's ``last.ckpt``) at
    ``--finetune-lr`` when given; resumed from ``last.ckpt`` when there is one."""
    start = [] if pretrained is None else [
        f"model.net.pretrained={pretrained}", f"model.optimizer.lr={args.finetune_lr}", f"model.scheduler.max_lr={args.finetune_lr}",
    ]
    run = _run_overrides(args, "uraft_phantom", seed, args.steps, f"uraft_{loss}_seed{seed}", run_dir)
    return [*run, f"loss={loss}", *start, *args.train]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder (runs inside it are resumed, never deleted)")
    parser.add_argument("--losses", nargs="+", default=["us"], choices=["us", "cyclic", "fa_cyclic"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--pretrain-steps", type=int, default=0, help="pre-training steps on generated textures per seed (0: none)")
    parser.add_argument("--finetune-lr", type=float, default=1.0e-4, help="learning rate of runs started from a pre-training")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--crop", type=int, default=256, help="training crop side, px (the phantom's images are 256)")
    parser.add_argument("--precision", default="bf16-mixed", help="Lightning precision of the network on the GPU")
    parser.add_argument("--methods", nargs="*", default=list(DEFAULT_METHODS), help="eval.py rows beside the networks")
    parser.add_argument("--cpu", action="store_true", help="run on the CPU (smoke runs)")
    parser.add_argument("--train", nargs="*", default=[], metavar="OVERRIDE", help="more train.py overrides")
    parser.add_argument("--eval", nargs="*", default=[], metavar="OVERRIDE", help="more eval.py overrides")
    args = parser.parse_args()
    if args.steps < 1 or args.batch < 1 or args.pretrain_steps < 0:
        parser.error(f"--steps, --batch, --pretrain-steps: expected >= 1, >= 1, >= 0, got {args.steps}, {args.batch}, {args.pretrain_steps}")

    from usflow.cli.common import compose_config
    from usflow.cli.evaluate import evaluate
    from usflow.cli.train import train

    configs = ROOT / "configs"

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = ["| run | steps | minutes |", "|---|---|---|"]
    checkpoints = []
    pretrained = {}
    for seed in args.seeds if args.pretrain_steps else []:
        run_dir = out / f"pretrain_seed{seed}"
        start = time.perf_counter()
        train(compose_config(configs, "train", pretrain_overrides(args, seed, run_dir), run_dir))
        pretrained[seed] = run_dir / "checkpoints" / "last.ckpt"
        log.append(f"| {run_dir.name} | {args.pretrain_steps} | {(time.perf_counter() - start) / 60:.1f} |")
        (out / "schedule.md").write_text("\n".join(log) + "\n")
    for loss in args.losses:
        for seed in args.seeds:
            run_dir = out / f"{loss}_seed{seed}"
            start = time.perf_counter()
            train(compose_config(configs, "train", train_overrides(args, loss, seed, run_dir, pretrained.get(seed)), run_dir))
            checkpoints.append(run_dir / "checkpoints" / "best.ckpt")
            log.append(f"| {run_dir.name} | {args.steps} | {(time.perf_counter() - start) / 60:.1f} |")
            (out / "schedule.md").write_text("\n".join(log) + "\n")
    eval_cfg = compose_config(configs, "eval", [], out / "eval")
    dropped = [f"~methods.{m}" for m in eval_cfg.methods if m not in args.methods]
    ckpts = "[" + ",".join(str(c) for c in checkpoints) + "]"
    start = time.perf_counter()
    overrides = [*dropped, *trainer_overrides(args), f"ckpt_path={ckpts}", "callbacks=none", *args.eval]
    evaluate(compose_config(configs, "eval", overrides, out / "eval"))
    log.append(f"| eval | | {(time.perf_counter() - start) / 60:.1f} |")
    (out / "schedule.md").write_text("\n".join(log) + "\n")
    print((out / "schedule.md").read_text())


if __name__ == "__main__":
    main()
