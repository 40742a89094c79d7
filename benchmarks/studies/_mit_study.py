"""The command line shared by the studies on held-out blocks of the MIT walk's training part."""

import argparse
import json
from pathlib import Path

from .defaults import DEFAULT_MOCAP, DEFAULT_OUT


def parser(prog, description, *, changed_from, example, seeds):
    """A parser with ``--mocap``, ``--params``, ``--seeds``, ``--jobs``, ``--quick`` and ``--out``.

    ``changed_from`` names what each ``--params`` dict changes, ``example``
    is a second dict for the help, and ``seeds`` the default number of seeds.
    """
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--mocap", type=Path, default=DEFAULT_MOCAP)
    parser.add_argument(
        "--params",
        type=json.loads,
        nargs="+",
        default=[{}],
        help=f"JSON dicts of parameters changed from {changed_from}, e.g. '{{}}' '{example}'",
    )
    parser.add_argument("--seeds", type=int, default=seeds)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="tiny networks, to check the command")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    return parser


def parse(parser, argv):
    """The parsed arguments, with the MIT file and every ``--params`` checked."""
    args = parser.parse_args(argv)
    if not args.mocap.is_file():
        parser.error(f"the MIT walking file is needed: {args.mocap} does not exist")
    if not all(isinstance(p, dict) for p in args.params):
        parser.error("each --params must be a JSON object")
    return args
