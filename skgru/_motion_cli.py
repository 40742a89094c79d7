"""``skgru train`` and ``skgru generate``: from motion files to a model and back.

``train`` reads BVH, ASF/AMC or MIT ``.mat`` files, resamples them to one
frame rate and fits ``Pipeline([MocapNormalizer(root_transform=True),
GRUSequenceRegressor(...)])``; the model file keeps, as metadata, the
skeleton, the frame rate and the channel layout, so that ``generate`` can
write new motion of that skeleton as BVH, a GIF, a PNG filmstrip or ``.npy``.
"""

import argparse
import ast
import dataclasses
import json
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np
from sklearn.exceptions import ConvergenceWarning

#: The frame rate of the MIT data, at which the recipe's settings were chosen.
DEFAULT_FRAME_RATE = 30.0
OUTPUT_SUFFIXES = (".bvh", ".gif", ".png", ".npy")
INPUT_SUFFIXES = (".bvh", ".amc", ".mat")
_MODEL_KIND = "skgru motion model"


class CommandError(Exception):
    """A problem with what the command was given, reported in one line."""


# --------------------------------------------------------------------------
# reading motion files


def find_asf(amc_path):
    """The ASF file beside an AMC file: same name, the subject's, or the only one."""
    amc_path = Path(amc_path)
    folder = amc_path.parent
    candidates = [folder / f"{amc_path.stem}.asf", folder / f"{amc_path.stem.split('_')[0]}.asf"]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    found = sorted(folder.glob("*.asf"))
    if len(found) == 1:
        return found[0]
    what = "no .asf file" if not found else f"{len(found)} .asf files"
    raise CommandError(
        f"{amc_path}: there is {what} beside it to give its skeleton; name one with --asf"
    )


def _mit_motions(path):
    from .datasets import load_mit_walking
    from .mocap import Motion, ground_invariant_to_absolute

    walking = load_mit_walking(path, check_sha256=False)
    specs = (("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),)
    specs += (("Zrotation", "Xrotation", "Yrotation"),) * (walking.skeleton.n_joints - 1)
    return [
        Motion(walking.skeleton, ground_invariant_to_absolute(seq), 1.0 / walking.frame_rate, specs)
        for seq in walking.data
    ]


def read_motion_file(path, *, asf=None, up_axis="y", amc_frame_rate=120.0, units=None):
    """The motions of one file (one, or three for the MIT file), absolute roots.

    ``units`` names the length unit of BVH and ASF files (the MIT file's is mm).
    """
    from .mocap import read_amc, read_asf, read_bvh

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in INPUT_SUFFIXES:
        raise CommandError(
            f"{path}: cannot tell the format from the extension {path.suffix!r} "
            f"(expected one of {', '.join(INPUT_SUFFIXES)})"
        )
    if not path.is_file():
        raise CommandError(f"{path}: no such file")
    if suffix == ".bvh":
        return [read_bvh(path, up_axis=up_axis, units=units)]
    if suffix == ".amc":
        asf = asf if asf is not None else find_asf(path)
        skeleton = read_asf(asf, up_axis=up_axis, units=units)
        return [read_amc(path, skeleton, frame_rate=amc_frame_rate)]
    return _mit_motions(path)


def _same_tree(a, b):
    return a.names == b.names and np.array_equal(a.parents, b.parents)


def read_motions(paths, frame_rate, **options):
    """Every motion of ``paths`` at ``frame_rate``; they must share one skeleton."""
    from .mocap import resample

    motions, first = [], None
    for path in paths:
        for motion in read_motion_file(path, **options):
            if first is None:
                first = (path, motion.skeleton)
            elif not _same_tree(motion.skeleton, first[1]):
                raise CommandError(
                    f"{path}: its skeleton ({motion.skeleton.n_joints} joints) is not that of "
                    f"{first[0]} ({first[1].n_joints} joints); one model learns one skeleton"
                )
            if not np.isclose(motion.frame_rate, frame_rate, rtol=1e-9):
                motion = resample(motion, frame_rate)
            motions.append(motion)
    return motions


# --------------------------------------------------------------------------
# train


def parse_param(text):
    """``NAME=VALUE`` -> (name, value): JSON, else a Python literal, else a string."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise CommandError(f"--param {text!r}: expected NAME=VALUE, such as max_iter=3")
    raw = raw.strip()
    for parse in (json.loads, ast.literal_eval):
        try:
            return name, parse(raw)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            continue
    return name, raw


def make_model(params, *, random_state, verbose):
    """The recipe's pipeline, with ``params`` set on the GRU (or, with ``step__``, anywhere)."""
    from sklearn.pipeline import Pipeline

    from .preprocessing import MocapNormalizer
    from .regressors import GRUSequenceRegressor
    from .reproduce.motion import MotionSettings

    gru = GRUSequenceRegressor(**MotionSettings().recurrent_params, random_state=random_state,
                               verbose=verbose)
    model = Pipeline([("normalizer", MocapNormalizer(root_transform=True)), ("gru", gru)])
    nested = {k: v for k, v in params.items() if "__" in k}
    plain = {k: v for k, v in params.items() if "__" not in k}
    try:
        gru.set_params(**plain)
        model.set_params(**nested)
    except ValueError as exc:
        raise CommandError(f"--param: {exc}") from None
    return model


def model_metadata(motions, frame_rate, paths):
    """What ``generate`` needs besides the fitted model, as plain JSON values."""
    first = motions[0]
    skeleton = first.skeleton
    return {
        "kind": _MODEL_KIND,
        "skeleton": skeleton.to_dict(),
        "frame_rate": float(frame_rate),
        "channels": skeleton.channel_names(),
        "layout": "6 channels per joint: exponential-map rotation, then offset; "
                  "absolute root, z up",
        "units": skeleton.units,
        "rotation_orders": list(first.rotation_orders),
        "channel_specs": [list(spec) for spec in first.channel_specs],
        "up_axis": first.up_axis,
        "end_sites": {str(k): [float(x) for x in v] for k, v in first.end_sites.items()},
        "sources": [os.fspath(p) for p in paths],
        "n_frames": int(sum(m.n_frames for m in motions)),
    }


def train(args, out=print):
    """Run ``skgru train``; returns the fitted model."""
    from . import persistence

    params = dict(parse_param(p) for p in args.param)
    motions = read_motions(args.files, args.frame_rate, asf=args.asf, up_axis=args.up_axis,
                           amc_frame_rate=args.amc_frame_rate, units=args.units)
    n_frames = sum(m.n_frames for m in motions)
    out(f"{len(motions)} motion(s), {n_frames} frames at {args.frame_rate:g} fps, "
        f"{motions[0].skeleton.n_joints} joints")
    model = make_model(params, random_state=args.random_state, verbose=not args.quiet)
    with warnings.catch_warnings():
        # The recipe trains for a fixed number of epochs, never to convergence.
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit([m.channels for m in motions])
    persistence.save(model, args.out, metadata=model_metadata(motions, args.frame_rate, args.files))
    out(f"Model: {args.out}")
    return model


# --------------------------------------------------------------------------
# generate


def _training_motion(metadata):
    """The skeleton and layout the model was trained on, as an empty Motion."""
    from .mocap import Motion, Skeleton

    if metadata.get("kind") != _MODEL_KIND or "skeleton" not in metadata:
        raise CommandError(
            "the model file has no motion metadata (skeleton, frame rate); make it with "
            "skgru train"
        )
    skeleton = Skeleton.from_dict(metadata["skeleton"])
    end_sites = {int(k): np.asarray(v, dtype=np.float64) for k, v in metadata["end_sites"].items()}
    specs = tuple(tuple(spec) for spec in metadata["channel_specs"])
    return Motion(skeleton, np.zeros((1, skeleton.n_channels)), 1.0 / metadata["frame_rate"],
                  specs, end_sites, metadata["up_axis"])


def write_output(motion, path, *, view="side", step=1):
    """Write ``motion`` as BVH, GIF, PNG filmstrip or .npy, by the extension."""
    from .mocap import plot_filmstrip, save_gif

    suffix = Path(path).suffix.lower()
    if suffix == ".bvh":
        motion.write(path)
    elif suffix == ".npy":
        np.save(path, motion.channels)
    elif suffix == ".gif":
        save_gif(motion.positions(), motion.skeleton, path, motion.frame_rate, step=step, view=view)
    else:
        frames = np.unique(np.linspace(0, motion.n_frames - 1, min(8, motion.n_frames)).astype(int))
        plot_filmstrip(motion.positions(), motion.skeleton, frames, path,
                       frame_rate=motion.frame_rate, view=view)


def generate(args, out=print):
    """Run ``skgru generate``; returns the generated Motion."""
    from . import persistence
    from .mocap import generate_motion

    if Path(args.out).suffix.lower() not in OUTPUT_SUFFIXES:
        raise CommandError(
            f"--out {args.out}: the extension must be one of {', '.join(OUTPUT_SUFFIXES)}"
        )
    trained = _training_motion(persistence.read_metadata(args.model))
    model = persistence.load(args.model)
    frame_rate = trained.frame_rate
    seeds = read_motions([args.seed], frame_rate, asf=args.asf, up_axis=args.up_axis,
                         amc_frame_rate=args.amc_frame_rate)
    seed = seeds[0]
    if not _same_tree(seed.skeleton, trained.skeleton):
        raise CommandError(
            f"--seed {args.seed}: its skeleton ({seed.skeleton.n_joints} joints) is not the one "
            f"the model was trained on ({trained.skeleton.n_joints} joints)"
        )
    seed = dataclasses.replace(trained, channels=seed.channels)
    if seed.n_frames < args.seed_frames:
        raise CommandError(
            f"--seed {args.seed}: it has {seed.n_frames} frames at {frame_rate:g} fps, fewer "
            f"than --seed-frames {args.seed_frames}"
        )
    motion = generate_motion(model, seed, args.frames, seed_frames=args.seed_frames,
                             noise_scale=args.noise_scale, random_state=args.random_state)
    write_output(motion, args.out, view=args.view, step=args.step)
    out(f"{motion.n_frames} frames at {frame_rate:g} fps: {args.out}")
    return motion


# --------------------------------------------------------------------------
# the command line


def _positive_float(text):
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _non_negative_float(text):
    value = float(text)
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return value


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def _add_reading_options(command):
    command.add_argument("--asf", metavar="PATH", type=Path, default=None,
                         help="the skeleton of .amc files (default: the .asf beside them)")
    command.add_argument("--up-axis", choices=("y", "z"), default="y",
                         help="the vertical axis of BVH and ASF files (default: y)")
    command.add_argument("--amc-frame-rate", metavar="F", type=_positive_float, default=120.0,
                         help="frames per second of .amc files, which do not say "
                              "(default: 120, the CMU database's)")


def add_commands(commands):
    """Add the ``train`` and ``generate`` subcommands to an argparse subparsers object."""
    train_parser = commands.add_parser(
        "train", help="train a motion model on BVH, ASF/AMC or MIT .mat files",
        description="Read the motion files, resample them to one frame rate and fit "
                    "Pipeline([MocapNormalizer(root_transform=True), GRUSequenceRegressor]) "
                    "with the settings of skgru reproduce; the model file keeps the skeleton, "
                    "the frame rate and the channel layout for skgru generate.",
    )
    train_parser.add_argument("files", metavar="FILE", nargs="+", type=Path,
                       help=".bvh, .amc (with its .asf) or the MIT motion.mat")
    train_parser.add_argument("--out", metavar="MODEL", type=Path, required=True,
                       help="the model file to write")
    train_parser.add_argument("--frame-rate", metavar="F", type=_positive_float,
                       default=DEFAULT_FRAME_RATE,
                       help=f"frames per second to train at (default: {DEFAULT_FRAME_RATE:g}, "
                            "as the recipe)")
    train_parser.add_argument("--param", metavar="NAME=VALUE", action="append", default=[],
                       help="a GRUSequenceRegressor parameter (repeatable; VALUE as JSON or a "
                            "Python literal, e.g. --param max_iter=3 --param hidden_size=16; "
                            "normalizer__NAME for the normaliser)")
    train_parser.add_argument("--units", metavar="UNIT", default=None,
                       help="the length unit of the files, for drawings (e.g. cm); BVH files "
                            "do not say")
    train_parser.add_argument("--random-state", metavar="R", type=int, default=0,
                       help="seed of the training (default: 0)")
    train_parser.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_reading_options(train_parser)

    gen = commands.add_parser(
        "generate", help="generate new motion with a model from skgru train",
        description="Continue the first frames of a seed file with the model and write the "
                    "new frames as BVH, a GIF, a PNG filmstrip or .npy (by OUT's extension).",
    )
    gen.add_argument("model", metavar="MODEL", type=Path, help="a model file of skgru train")
    gen.add_argument("--seed", metavar="FILE", type=Path, required=True,
                     help="motion of the training skeleton to start from (.bvh, .amc or, its "
                          "first sequence, the MIT .mat)")
    gen.add_argument("--frames", metavar="N", type=_positive_int, required=True,
                     help="number of frames to generate")
    gen.add_argument("--out", metavar="OUT", type=Path, required=True,
                     help="output .bvh, .gif, .png or .npy (channels, absolute root)")
    gen.add_argument("--seed-frames", metavar="K", type=_positive_int, default=50,
                     help="seed frames the model sees (default: 50)")
    gen.add_argument("--noise-scale", metavar="S", type=_non_negative_float, default=0.0,
                     help="noise of each generated frame: the predicted standard deviation "
                          "(Gaussian models) or the residual one, times S (default: 0, "
                          "deterministic)")
    gen.add_argument("--random-state", metavar="R", type=int, default=None,
                     help="seed of the noise")
    gen.add_argument("--view", choices=("side", "front", "3d"), default="side",
                     help="view of a GIF or PNG (default: side)")
    gen.add_argument("--step", metavar="K", type=_positive_int, default=1,
                     help="draw every K-th frame in a GIF (default: 1)")
    _add_reading_options(gen)




def run(args):
    """Run ``train`` or ``generate`` on parsed arguments; returns the exit status."""
    try:
        if args.command == "train":
            train(args)
        else:
            generate(args)
    except (CommandError, ImportError, OSError, ValueError, TypeError) as exc:
        print(f"skgru {args.command}: {exc}", file=sys.stderr)
        return 1
    return 0
