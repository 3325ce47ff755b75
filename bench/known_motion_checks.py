"""Does a registrar read motion from the images, or answer with a template? Checks with a known answer.

    .venv/bin/python bench/known_motion_checks.py CHECKPOINT ... [--classical farneback dis] [--out FILE.md]
        [--frames real|validation|fluid_textures] [--threads 1] [--figure FILE.png] [--shift-gain PX ...]
        [--translation-error PX ...] [--shift-parts] [--input-scale K] [--frame-scale S] [--anechoic] [--iterations N]
        [--own-starts N] [--per-frame]

For each registrar (a usflow checkpoint or weights file: a network or a pipeline, ``FILE@K`` for stage ``K``
of a pipeline alone; or a classical method by name) and each frame, :func:`usflow.eval.known_motion.known_motion_checks`: mean |u| between two identical
copies and between two copies with independent noise (σ = 2 grey levels), and the mean error on a known
(+2, −1) px shift and on a smooth warp of up to 4 px. ``--frames real``: the clinical crops of
``shared/data/real_frames.npz`` (reported only, never used to choose anything); ``validation``: the 2 N frame
of each validation location of the phantom default (what a choice may look at); ``fluid_textures``: nine
generated B-mode textures (:func:`usflow.data.textures.random_ultrasound_texture`), each with one large anechoic
region, from a seed no training uses: not the phantom's physics, and like clinical frames with fluid (bladder, cysts)
where the two images share only noise, so a registrar must take the motion there from the tissue around it (what
a choice may look at, too). Prints a Markdown table
(mean over frames, and the worst frame) and writes it to ``--out`` when given (never overwritten);
``--figure``: per registrar, the motion |u| it reports between two identical copies of the first frame
(a template shows as structure where there should be none). ``--shift-gain PX ...``: also, per registrar, the
median motion it reports for a constant shift of each PX, lateral and axial, divided by PX (mean over frames;
1 reads the shift exactly, below 1 shrinks it: :func:`usflow.eval.known_motion.shift_gain`). ``--translation-error
PX ...``: also the mean error of a constant shift of each PX, lateral and axial (flat in PX for a registrar that
matches the images; growing with it where the gain varies over the image: :func:`usflow.eval.known_motion.
translation_error`). ``--shift-parts``:
also the (+2, −1) px shift's error split into its bias (the median flow's miss) and its spread (the flow's
departure from a constant), and how closely that departure follows the flow reported between identical copies
(:func:`usflow.eval.known_motion.shift_error_parts`; nan where either flow is constant). ``--input-scale K``: every
registrar runs on both frames upsampled K× and its flow is brought back, so each motion is K× larger in the
registrar's own pixels (does a dead zone belong to the images, or to the registrar's pixel grid?).
``--frame-scale S``: every frame is resampled S times its size before the checks (area below 1, bicubic above), and
the known motions stay in its new pixels: the same anatomy from a scanner whose speckle spans S times as many
pixels (how a registrar trained at one scale copes with images of another).
``--iterations N``: every network runs N update iterations instead of its trained count.
``--anechoic``: also the motion reported between identical copies on each frame's anechoic pixels (fluid,
shadow) and on the rest (:func:`usflow.eval.known_motion.identical_motion_by_echo`): where a template lives.
``--own-starts N``: also, per registrar that takes a warm start, the error on a smooth warp of up to 4 px (frame
``i``'s from seed ``i``) registered N times, the first from zero and each next pass from the previous pass's flow
(:func:`usflow.eval.known_motion.own_start_errors`): flat for a registrar that returns its own answer, growing for
one that drifts along a warm-started video.
``--per-frame``: also each frame's four checks beside the mean and worst (on ``--frames real``, the figures
``tests/test_shipped_uraft.py`` gates, crop by crop).
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from usflow.data.resample import resample_flows, resample_frames  # noqa: E402
from usflow.data.textures import random_ultrasound_texture  # noqa: E402
from usflow.eval.known_motion import (AXES, CHECKS, identical_motion_by_echo, known_motion_checks,  # noqa: E402
                                      own_start_errors, shift_error_parts, shift_gain, translation_error)
from usflow.eval.statistics import nan_mean  # noqa: E402
from usflow.flow import flow_to_numpy  # noqa: E402
from usflow.registration import CLASSICAL, load_registrar, read_checkpoint  # noqa: E402
from usflow.streaming import takes_warm_start  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL_FRAMES = ROOT.parent / "shared" / "data" / "real_frames.npz"
# --frames fluid_textures: how many, and their side in px; their seed stream is their own (training draws textures
# from torch's generator), so no network has seen them
FLUID_TEXTURES = (9, 256)
FLUID_TEXTURE_SEED = 20261218


def frames(kind: str) -> dict[str, np.ndarray]:
    """Named ``(H, W)`` uint8 frames: the clinical crops, the phantom default's validation frames at 2 N, or
    generated textures that each hold one large anechoic region (:data:`FLUID_TEXTURES`)."""
    if kind == "real":
        with np.load(REAL_FRAMES) as data:
            return {name: data[name] for name in data.files}
    if kind == "fluid_textures":
        count, size = FLUID_TEXTURES
        return {f"texture_{i}": np.round(255 * random_ultrasound_texture(size, np.random.default_rng([FLUID_TEXTURE_SEED, i]),
                                                                          fluid_probability=1.0)).astype(np.uint8)
                for i in range(count)}
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(str(ROOT / "configs"), version_base=None):
        datamodule = instantiate(compose("eval").data)
    datamodule.setup()
    return {seq.name: seq.load_image(0) for seq in datamodule.split_sequences("val")}


def resampled(images: dict[str, np.ndarray], factor: float) -> dict[str, np.ndarray]:
    """``images`` (named ``(H, W)`` uint8 frames) each resampled ``factor`` times its size (area averaging below 1,
    bicubic above)."""
    if factor == 1:
        return images
    interpolation = cv2.INTER_AREA if factor < 1 else cv2.INTER_CUBIC
    return {name: cv2.resize(image, None, fx=factor, fy=factor, interpolation=interpolation) for name, image in images.items()}


def registrar_name(spec: str) -> str:
    if spec in CLASSICAL:
        return spec
    path, _, stage = spec.partition("@")
    name = read_checkpoint(path).get("hyper_parameters", {}).get("name", Path(path).stem)
    return f"{name}, stage {stage} alone" if stage else name


def registrar_names(specs: list[str]) -> list[str]:
    """:func:`registrar_name` of each spec; a name that repeats (e.g. two checkpoints of one run) gets its spec."""
    names = [registrar_name(spec) for spec in specs]
    return [f"{name} ({spec})" if names.count(name) > 1 else name for name, spec in zip(names, specs)]


def build(spec: str, num_iters: int | None = None) -> torch.nn.Module:
    """A classical method by name, a registrar from its file, or stage ``K`` of a pipeline file (``FILE@K``);
    ``num_iters``: a network's update iterations at test time (``None``: as trained)."""
    if spec in CLASSICAL:
        return CLASSICAL[spec]()
    path, _, stage = spec.partition("@")
    net = load_registrar(path, num_iters=num_iters)
    return net.stages[int(stage)] if stage else net


class Upsampled(torch.nn.Module):
    """``registrar`` run on both frames upsampled ``factor``× (bicubic), its flow ``(N, 2, H·k, W·k)`` brought back
    to ``(N, 2, H, W)`` (averaged over each ``factor``² block, divided by ``factor``): every motion is ``factor``×
    larger in the registrar's own pixels, the frames are the same."""

    def __init__(self, registrar: torch.nn.Module, factor: int):
        super().__init__()
        self.registrar, self.factor = registrar, factor

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        h, w = deformed.shape[-2:]
        size = (h * self.factor, w * self.factor)
        return resample_flows(self.registrar(resample_frames(deformed, size), resample_frames(reference, size)), (h, w))


class Memoized:
    """``registrar``, each pair of frames registered once: the checks move the same frame by the same known motion
    (identical copies, the (+2, −1) px shift) in more than one table."""

    def __init__(self, registrar):
        self.registrar = registrar
        self.flows: dict[bytes, torch.Tensor] = {}

    def __call__(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        key = hashlib.sha1(deformed.numpy().tobytes() + reference.numpy().tobytes()).digest()
        if key not in self.flows:
            self.flows[key] = self.registrar(deformed, reference)
        return self.flows[key]


@torch.no_grad()
def identical_frame_figure(nets: dict[str, torch.nn.Module], image: np.ndarray, path: Path) -> None:
    """The frame, then each registrar's |u| (px) between two identical copies of it, one colour scale."""
    frame = torch.from_numpy(image.astype(np.float32) / 255.0)[None, None]
    magnitudes = {name: np.linalg.norm(flow_to_numpy(net(frame, frame)[0]), axis=-1) for name, net in nets.items()}
    top = max(0.5, max(float(m.max()) for m in magnitudes.values()))
    fig, axes = plt.subplots(1, len(nets) + 1, figsize=(3.2 * (len(nets) + 1), 3.4))
    axes[0].imshow(image, cmap="gray")
    axes[0].set_title("frame (both images)")
    for ax, (name, magnitude) in zip(axes[1:], magnitudes.items()):
        shown = ax.imshow(magnitude, cmap="magma", vmin=0, vmax=top)
        ax.set_title(f"{name}\nmean |u| {magnitude.mean():.2f} px", fontsize=8)
    for ax in axes:
        ax.axis("off")
    fig.colorbar(shown, ax=axes, fraction=0.02, label="|u| px (truth: 0)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def shift_table(nets: dict, images: dict[str, np.ndarray], shifts: list[float], measure, number: str, caption: str) -> list[str]:
    """Table lines of ``measure(registrar, image, px, axis)`` (mean over ``images``) for every registrar, axis and
    shift in ``shifts``, each number formatted by ``number``, under ``caption`` (``{n}``: the number of frames);
    each row is printed as it is done."""
    lines = ["", caption.format(n=len(images)), "", "| registrar | axis | " + " | ".join(f"{px:g} px" for px in shifts) + " |",
             "|---|---|" + "---|" * len(shifts)]
    for name, net in nets.items():
        for axis in AXES:
            values = [np.mean([measure(net, image, px, axis) for image in images.values()]) for px in shifts]
            lines.append(f"| {name} | {axis} | " + " | ".join(number.format(v) for v in values) + " |")
            print(lines[-1], flush=True)
    return lines


def own_start_table(nets: dict, images: dict[str, np.ndarray], passes: int) -> list[str]:
    """Table lines of :func:`own_start_errors` (mean over ``images``, frame ``i`` warped from seed ``i``) after passes
    1, 2, 4, … and ``passes``, for every registrar of ``nets`` (:class:`Memoized`) that takes a warm start; each row
    is printed as it is done."""
    shown = sorted({*(2 ** k for k in range(passes.bit_length())), passes})
    lines = ["", f"Error (px, mean over the {len(images)} frames) on a smooth warp of up to 4 px after each pass, the first "
             "from zero flow and each next one from the previous pass's flow.", "",
             "| registrar | " + " | ".join(f"pass {n}" for n in shown) + " |", "|---|" + "---|" * len(shown)]
    for name, net in nets.items():
        if not takes_warm_start(net.registrar):
            continue
        runs = [own_start_errors(net.registrar, image, passes=passes, seed=i) for i, image in enumerate(images.values())]
        errors = np.mean(runs, axis=0)
        lines.append(f"| {name} | " + " | ".join(f"{errors[n - 1]:.3f}" for n in shown) + " |")
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*", help="usflow checkpoints or weights files")
    parser.add_argument("--classical", nargs="*", default=["farneback", "dis"], choices=list(CLASSICAL))
    parser.add_argument("--frames", choices=("real", "validation", "fluid_textures"), default="real")
    parser.add_argument("--out", default=None, help="also write the table here (must not exist)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--figure", default=None, help="also draw the identical-frame motion of each registrar here")
    parser.add_argument("--shift-gain", nargs="*", type=float, default=[], metavar="PX",
                        help="also the reported / true motion of constant shifts of PX, lateral and axial")
    parser.add_argument("--translation-error", nargs="*", type=float, default=[], metavar="PX",
                        help="also the mean error |u - s| of constant shifts of PX, lateral and axial")
    parser.add_argument("--shift-parts", action="store_true",
                        help="also split the shift error into the shift misread as a whole and the flow's spread")
    parser.add_argument("--per-frame", action="store_true", help="also each frame's checks (the real-frame gate's figures)")
    parser.add_argument("--anechoic", action="store_true",
                        help="also the identical-frame motion on the frames' anechoic pixels and on the rest")
    parser.add_argument("--input-scale", type=int, default=1, metavar="K",
                        help="run every registrar on the frames upsampled K times (motions K times larger in its pixels)")
    parser.add_argument("--frame-scale", type=float, default=1.0, metavar="S",
                        help="resample every frame S times its size first (the known motions in its new pixels)")
    parser.add_argument("--iterations", type=int, default=None, metavar="N",
                        help="run every network with N update iterations (default: its trained count)")
    parser.add_argument("--own-starts", type=int, default=0, metavar="N",
                        help="also the warp error over N passes, each from the previous pass's flow (warm-startable registrars)")
    args = parser.parse_args()
    if args.own_starts < 0 or (args.own_starts and args.input_scale > 1):
        parser.error(f"--own-starts {args.own_starts}: expected a number of passes >= 1, without --input-scale")
    if args.iterations is not None and args.iterations < 1:
        parser.error(f"--iterations {args.iterations}: expected at least 1")
    if args.input_scale < 1:
        parser.error(f"--input-scale {args.input_scale}: expected a whole factor >= 1")
    if not 0.25 <= args.frame_scale <= 4:
        parser.error(f"--frame-scale {args.frame_scale}: expected a factor from 0.25 to 4")
    for option, shifts in (("--shift-gain", args.shift_gain), ("--translation-error", args.translation_error)):
        if any(px == 0 for px in shifts):
            parser.error(f"{option} {shifts}: expected non-zero shifts in px")
    for given in (args.out, args.figure):
        if given and Path(given).exists():
            parser.error(f"--out, --figure {given}: exists; name a new file")
    torch.set_num_threads(args.threads)
    images = resampled(frames(args.frames), args.frame_scale)
    header = ["registrar", *[f"{c} (mean)" for c in CHECKS], *[f"{c} (worst)" for c in CHECKS]]
    scaled = f", resampled {args.frame_scale:g}x" if args.frame_scale != 1 else ""
    scaled += f", each registrar run on them upsampled {args.input_scale}x" if args.input_scale > 1 else ""
    scaled += f", each network with {args.iterations} update iterations" if args.iterations else ""
    lines = [f"Known-answer checks on {len(images)} {args.frames} frames (px){scaled}.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    specs = [*args.classical, *args.checkpoints]
    nets, per_frame = {}, {}
    for name, spec in zip(registrar_names(specs), specs):
        registrar = build(spec, args.iterations)
        net = nets[name] = Memoized(registrar if args.input_scale == 1 else Upsampled(registrar, args.input_scale))
        results = per_frame[name] = [known_motion_checks(net, image) for image in images.values()]
        means = [np.mean([r[c] for r in results]) for c in CHECKS]
        worst = [np.max([r[c] for r in results]) for c in CHECKS]
        lines.append("| " + " | ".join([name, *(f"{v:.3f}" for v in (*means, *worst))]) + " |")
        print(lines[-1], flush=True)
    if args.per_frame:
        lines += ["", "Each frame (px).", "", "| registrar | frame | " + " | ".join(CHECKS) + " |",
                  "|---|---|" + "---|" * len(CHECKS)]
        lines += [f"| {name} | {frame} | " + " | ".join(f"{result[c]:.3f}" for c in CHECKS) + " |"
                  for name, results in per_frame.items() for frame, result in zip(images, results)]
    if args.shift_gain:
        lines += shift_table(nets, images, args.shift_gain, shift_gain, "{:.2f}",
                             "Reported / true motion of a constant shift (median over pixels, mean over the {n} frames).")
    if args.translation_error:
        lines += shift_table(nets, images, args.translation_error, translation_error, "{:.3f}",
                             "Mean error |u - s| (px) of a constant shift s (mean over the {n} frames).")
    if args.shift_parts:
        lines += ["", f"The shift error's parts (px, mean over the {len(images)} frames): bias |median flow - shift|, "
                  "spread mean |u - median flow|, and the correlation of u - median flow with the flow between "
                  "identical copies.", "", "| registrar | bias | spread | spread follows identical |", "|---|---|---|---|"]
        for name, net in nets.items():
            parts = [shift_error_parts(net, image) for image in images.values()]
            means = [np.mean([p[k] for p in parts]) for k in ("bias_px", "spread_px", "spread_follows_identical")]
            lines.append(f"| {name} | " + " | ".join(f"{m:.3f}" for m in means) + " |")
            print(lines[-1], flush=True)
    if args.anechoic:
        lines += ["", f"Motion between identical copies (px, mean over the {len(images)} frames; nan: no such pixels) on "
                  "the anechoic pixels (the frame blurred by 3 px below 0.05 grey) and on the rest.", "",
                  "| registrar | anechoic share | anechoic | echoic | anechoic (worst frame) |", "|---|---|---|---|---|"]
        for name, net in nets.items():
            parts = [identical_motion_by_echo(net, image) for image in images.values()]
            anechoic = [p["anechoic_px"] for p in parts]
            values = [np.mean([p["anechoic_share"] for p in parts]), nan_mean(anechoic),
                      nan_mean([p["echoic_px"] for p in parts]), np.nan if np.isnan(anechoic).all() else np.nanmax(anechoic)]
            lines.append(f"| {name} | " + " | ".join(f"{v:.3f}" for v in values) + " |")
            print(lines[-1], flush=True)
    if args.own_starts:
        lines += own_start_table(nets, images, args.own_starts)
    table = "\n".join(lines) + "\n"
    print(table)
    if args.out:
        Path(args.out).write_text(table)
    if args.figure:
        identical_frame_figure(nets, next(iter(images.values())), Path(args.figure))


if __name__ == "__main__":
    main()
