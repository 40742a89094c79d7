"""What the commands share: argument types, the motion-reading options, errors."""

import argparse
import ast
import json
import os
import re
import sys
from pathlib import Path


class CommandError(Exception):
    """A problem with what the command was given, reported in one line."""


def positive_float(text):
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def non_negative_float(text):
    value = float(text)
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return value


def correlation_or_fitted(text):
    """A number in [-1, 1], or "fitted"."""
    if text == "fitted":
        return text
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not -1.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [-1, 1] or 'fitted', got {text}")
    return value


def positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def existing_file(text):
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    return path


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


def add_overwrite_option(command):
    """``--overwrite``: without it, an --out that exists is refused."""
    command.add_argument(
        "--overwrite",
        action="store_true",
        help="replace --out if it exists (never a file the command reads)",
    )


def check_output(out, *, reads, overwrite, replaceable=None):
    """Refuse an --out that would lose a file, before any work is done.

    ``reads`` are the files the command reads, which it never replaces; an
    existing --out needs ``overwrite``, and, where ``replaceable`` is given,
    ``replaceable(out)`` to hold (a file of the kind the command writes).
    """
    out = Path(out)
    if out.is_dir():
        raise CommandError(f"--out {out}: is a folder; give the name of a file")
    folder = out.absolute().parent
    if not folder.is_dir():
        raise CommandError(f"--out {out}: the folder {folder} does not exist")
    if not out.exists():
        return
    if any(Path(p).exists() and os.path.samefile(out, p) for p in reads if p is not None):
        raise CommandError(f"--out {out}: is a file this command reads; write to another file")
    if not overwrite:
        raise CommandError(f"--out {out}: the file exists; pass --overwrite to replace it")
    if replaceable is not None and not replaceable(out):
        raise CommandError(
            f"--out {out}: the file exists and is not one this command writes; "
            "it is not replaced, even with --overwrite"
        )


#: The frame rate of ``.amc`` files when nothing says otherwise: the CMU database's.
AMC_FRAME_RATE = 120.0


def add_reading_options(command, *, from_model=False):
    """The options that say how motion files are read (``read_motion_file``'s).

    ``from_model``: the command reads motion for a model file, whose
    up axis and ``.amc`` frame rate are the defaults (see :func:`reading_options`).
    """
    command.add_argument(
        "--asf",
        metavar="PATH",
        type=Path,
        default=None,
        help="the skeleton of .amc files (default: the .asf beside them)",
    )
    command.add_argument(
        "--up-axis",
        choices=("y", "z"),
        default=None if from_model else "y",
        help="the vertical axis of BVH and ASF files (default: "
        + ("the one the model was trained with)" if from_model else "y)"),
    )
    command.add_argument(
        "--amc-frame-rate",
        metavar="F",
        type=positive_float,
        default=None if from_model else AMC_FRAME_RATE,
        help="frames per second of .amc files, which do not say (default: "
        + (
            "the one the model's training files were read at, else 120)"
            if from_model
            else "120, the CMU database's)"
        ),
    )


def reading_options(args, model_metadata=None):
    """The parsed reading options, as keyword arguments of ``read_motions``.

    An option left out takes the value that the model file's
    ``model_metadata`` records: a seed is read as the training files were.
    """
    recorded = model_metadata or {}
    up_axis = args.up_axis if args.up_axis is not None else recorded.get("up_axis", "y")
    amc_frame_rate = args.amc_frame_rate
    if amc_frame_rate is None:
        amc_frame_rate = recorded.get("amc_frame_rate", AMC_FRAME_RATE)
    return {"asf": args.asf, "up_axis": up_axis, "amc_frame_rate": amc_frame_rate}


def report_errors(command, function, args):
    """Run ``function(args)``; a problem with the input is one line on stderr and status 1."""
    try:
        function(args)
    except (CommandError, ImportError, OSError, ValueError, TypeError) as exc:
        print(f"skgru {command}: {exc}", file=sys.stderr)
        return 1
    return 0
