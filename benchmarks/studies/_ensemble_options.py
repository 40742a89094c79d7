"""The command-line options of the studies that sample an ensemble: its members and its draw."""

import json

DRAWS = ("moments", "members")


def add_arguments(parser, *, ensemble, several_draws):
    """Add ``--member-params`` and ``--draw``; ``ensemble`` names the ensemble in the help.

    With ``several_draws``, ``--draw`` takes one or more draws, each measured
    on the same fit; otherwise one.
    """
    add_member_params(parser, ensemble=ensemble)
    parser.add_argument(
        "--draw",
        nargs="+" if several_draws else None,
        choices=DRAWS,
        default=["moments"] if several_draws else "moments",
        help=f"how {ensemble} draws its frames (SeedEnsembleRegressor.sample's draw)",
    )


def add_member_params(parser, *, ensemble):
    """Add ``--member-params`` alone; ``ensemble`` names the ensemble in the help."""
    parser.add_argument(
        "--member-params",
        type=json.loads,
        default=None,
        help=f"{ensemble}'s member_params as a JSON list (default: the recipe's)",
    )


def check(parser, args):
    """Refuse, through ``parser``, a ``--member-params`` that is not a list of JSON objects."""
    members = args.member_params
    if members is not None and not (
        isinstance(members, list) and all(isinstance(p, dict) for p in members)
    ):
        parser.error("--member-params must be a JSON list of objects")
