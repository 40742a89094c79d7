"""The ``skgru`` command line (also ``python -m skgru``): a dispatcher.

Each command is a module of :mod:`skgru._commands` that gives
``add_parser(commands)`` and ``run(args)``.
"""

import argparse
import sys

from ._commands import generate, reproduce, train
from ._version import __version__

#: Command name -> its module, in the order ``skgru --help`` lists them.
COMMANDS = {"reproduce": reproduce, "train": train, "generate": generate}


def build_parser():
    """The argument parser of ``skgru`` and its commands."""
    parser = argparse.ArgumentParser(
        prog="skgru",
        description="skgru: scikit-learn estimators for gated recurrent sequence models.",
    )
    parser.add_argument("--version", action="version", version=f"skgru {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands.required = True
    for module in COMMANDS.values():
        module.add_parser(commands)
    return parser


def main(argv=None):
    """Run the ``skgru`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    return COMMANDS[args.command].run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
