"""``skgru generate``: a model file of ``skgru train`` and a seed file in, new motion out.

The new frames are written as BVH, a GIF, a PNG filmstrip, ``.npy`` or a 3-D
viewer page (``.html``), by the output's extension.
"""

import dataclasses
from pathlib import Path

import numpy as np

from .. import persistence
from .._replacing import replacing
from ..mocap import (
    generate_motion,
    motion_from_metadata,
    plot_filmstrip,
    read_motions,
    save_gif,
    save_html,
)
from ._options import (
    CommandError,
    add_overwrite_option,
    add_reading_options,
    check_output,
    correlation_or_fitted,
    non_negative_float,
    positive_int,
    reading_options,
    report_errors,
)

OUTPUT_SUFFIXES = (".bvh", ".gif", ".png", ".npy", ".html")


def write_output(motion, path, *, view="side", step=1, compare=None):
    """Write ``motion`` as BVH, GIF, PNG filmstrip, .npy or a viewer page, by the extension.

    ``compare``, a Motion of the same skeleton, is shown beside it in a page.
    """
    suffix = Path(path).suffix.lower()
    if suffix in (".html", ".bvh"):
        # Their writers replace a file that is there only once the new one is whole.
        _write(motion, path, suffix, view, step, compare)
        return
    with replacing(path) as partial:
        _write(motion, partial, suffix, view, step, compare)


def _write(motion, path, suffix, view, step, compare):
    if suffix == ".html":
        shown = [motion] if compare is None else [compare, motion]
        labels = (
            ["generated"] if compare is None else ["real continuation (seed file)", "generated"]
        )
        save_html(path, shown, labels=labels, title=f"skgru generate: {Path(path).name}")
    elif suffix == ".bvh":
        motion.write(path)
    elif suffix == ".npy":
        # Through a handle: np.save adds ".npy" to a name that does not end
        # with it in lower case.
        with open(path, "wb") as f:
            np.save(f, motion.channels)
    elif suffix == ".gif":
        save_gif(motion.positions(), motion.skeleton, path, motion.frame_rate, step=step, view=view)
    else:
        frames = np.unique(np.linspace(0, motion.n_frames - 1, min(8, motion.n_frames)).astype(int))
        plot_filmstrip(
            motion.positions(),
            motion.skeleton,
            frames,
            path,
            frame_rate=motion.frame_rate,
            view=view,
        )


def _check_output(args):
    suffix = Path(args.out).suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise CommandError(
            f"--out {args.out}: the extension must be one of {', '.join(OUTPUT_SUFFIXES)}"
        )
    if args.compare and suffix != ".html":
        raise CommandError(
            f"--compare shows the seed file's continuation beside the generated motion in a "
            f"viewer page; --out {args.out} is not one (use an .html output)"
        )


def _seed_motion(args, trained, metadata):
    """The seed file's first motion, in the layout the model was trained on.

    Read with the model's up axis and ``.amc`` frame rate where the command
    line does not give them.
    """
    options = reading_options(args, metadata)
    seed = read_motions([args.seed], trained.frame_rate, **options)[0]
    if not seed.skeleton.same_tree(trained.skeleton):
        raise CommandError(
            f"--seed {args.seed}: its skeleton is not the one the model was trained on "
            f"({trained.skeleton.tree_difference(seed.skeleton)})"
        )
    seed = dataclasses.replace(trained, channels=seed.channels)
    if seed.n_frames < args.seed_frames:
        raise CommandError(
            f"--seed {args.seed}: it has {seed.n_frames} frames at {trained.frame_rate:g} fps, "
            f"fewer than --seed-frames {args.seed_frames}"
        )
    return seed


def _real_continuation(seed, args, out):
    """The seed file's own frames after the seed frames, as many as generated, or None."""
    real = seed.channels[args.seed_frames : args.seed_frames + args.frames]
    if real.shape[0] == 0:
        out(
            f"--compare: {args.seed} has no frames after the first {args.seed_frames}; the "
            "page shows the generated motion alone"
        )
        return None
    if real.shape[0] < args.frames:
        out(
            f"--compare: {args.seed} has {real.shape[0]} frames after the seed, fewer than the "
            f"{args.frames} generated; its panel stops there"
        )
    return dataclasses.replace(seed, channels=real)


def _set_error_model(model, error_model):
    """Set ``error_model`` on every fitted network of a loaded model, in place.

    Its training does not depend on it, so a fitted model can change it.
    """
    regressor = model[-1] if hasattr(model, "steps") else model
    for network in getattr(regressor, "estimators_", [regressor]):
        network.set_params(error_model=error_model)


def generate(args, out=print):
    """Run ``skgru generate`` on parsed arguments; returns the generated Motion."""
    _check_output(args)
    check_output(args.out, reads=[args.model, args.seed, args.asf], overwrite=args.overwrite)
    metadata = persistence.read_metadata(args.model)
    trained = motion_from_metadata(metadata)
    model = persistence.load(args.model)
    if args.error_model is not None:
        _set_error_model(model, args.error_model)
    seed = _seed_motion(args, trained, metadata)
    motion = generate_motion(
        model,
        seed,
        args.frames,
        seed_frames=args.seed_frames,
        noise_scale=args.noise_scale,
        noise_correlation=args.noise_correlation,
        random_state=args.random_state,
    )
    compare = _real_continuation(seed, args, out) if args.compare else None
    write_output(motion, args.out, view=args.view, step=args.step, compare=compare)
    out(f"{motion.n_frames} frames at {trained.frame_rate:g} fps: {args.out}")
    return motion


def add_parser(commands):
    """Add ``generate`` to an argparse subparsers object."""
    parser = commands.add_parser(
        "generate",
        help="generate new motion with a model from skgru train",
        description="Continue the first frames of a seed file with the model and write the "
        "new frames as BVH, a GIF, a PNG filmstrip, .npy or a 3-D viewer page "
        "(.html) (by OUT's extension).",
    )
    parser.add_argument("model", metavar="MODEL", type=Path, help="a model file of skgru train")
    parser.add_argument(
        "--seed",
        metavar="FILE",
        type=Path,
        required=True,
        help="motion of the training skeleton to start from (.bvh, .amc or, "
        "its first sequence, the MIT .mat)",
    )
    parser.add_argument(
        "--frames",
        metavar="N",
        type=positive_int,
        required=True,
        help="number of frames to generate",
    )
    parser.add_argument(
        "--out",
        metavar="OUT",
        type=Path,
        required=True,
        help="output .bvh, .gif, .png, .npy (channels, absolute root) or .html "
        "(a page that plays it in 3-D in a browser)",
    )
    parser.add_argument(
        "--seed-frames",
        metavar="K",
        type=positive_int,
        default=50,
        help="seed frames the model sees (default: 50)",
    )
    parser.add_argument(
        "--noise-scale",
        metavar="S",
        type=non_negative_float,
        default=0.0,
        help="noise of each generated frame: the predicted standard deviation "
        "(Gaussian models) or the residual one, times S; for a mixture model, S "
        "times a draw's distance from the mean (default: 0, deterministic)",
    )
    parser.add_argument(
        "--noise-correlation",
        metavar="R",
        type=correlation_or_fitted,
        default=0.0,
        help="how each frame's noise carries over to the next: a number in [-1, 1], or "
        "'fitted' for the correlation of the model's own errors from one step to "
        "the next (default: 0, each frame's drawn on its own)",
    )
    parser.add_argument(
        "--error-model",
        choices=("auto", "independent", "ar1"),
        default=None,
        help="how the model's one-step errors carry over to the next frames: 'ar1' takes "
        "each frame's error into the next one's distribution, 'independent' draws every "
        "frame on its own, 'auto' is 'ar1' for a network of point predictions and "
        "'independent' for one with a distribution (default: the model's own; skgru "
        "train's recipe is 'independent')",
    )
    parser.add_argument(
        "--random-state", metavar="R", type=int, default=None, help="seed of the noise"
    )
    parser.add_argument(
        "--view",
        choices=("side", "front", "3d"),
        default="side",
        help="view of a GIF or PNG (default: side)",
    )
    parser.add_argument(
        "--step",
        metavar="K",
        type=positive_int,
        default=1,
        help="draw every K-th frame in a GIF (default: 1)",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="in an .html page, show the seed file's own frames after the seed "
        "beside the generated ones (as many as it has)",
    )
    add_overwrite_option(parser)
    add_reading_options(parser, from_model=True)
    return parser


def run(args):
    """Run ``skgru generate``; returns the exit status."""
    return report_errors("generate", generate, args)
