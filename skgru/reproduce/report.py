"""DIR/report.md and DIR/report.json: the reproduction's numbers, claim by claim.

The JSON holds every number under stable keys (undefined values, such as
the gait period of a motion that does not move, are null); the markdown
shows the same numbers as tables, each quality target marked met or missed.
Both are written from one :class:`Reproduction`, the experiments' typed
results; the markdown is assembled from one function per section
(:mod:`skgru.reproduce.sections`).

Schema version 2 added the ``adding`` section and its settings (the adding
problem); every key of version 1 is unchanged.
"""

import json
import os
from dataclasses import dataclass

from . import motion_sections, sections
from .results import to_json
from .targets import TARGETS, evaluate_targets

SCHEMA_VERSION = 2

__all__ = [
    "SCHEMA_VERSION",
    "TARGETS",
    "MotionData",
    "Reproduction",
    "evaluate_targets",
    "markdown",
    "write",
]


@dataclass
class MotionData:
    """Whether the MIT walking file was found, where, and otherwise how to get it."""

    found: bool
    path: str = None
    how_to_get: str = None


@dataclass
class Reproduction:
    """Everything report.json and report.md say, as the experiments returned it.

    ``settings`` maps ``"memory"``, ``"adding"`` and ``"motion"`` to the
    settings dataclasses; ``targets`` maps a key of :data:`TARGETS` to a
    :class:`~skgru.reproduce.targets.Target`; ``figures`` a figure's key to
    its file name. ``motion`` is None without the MIT file.
    """

    schema_version: int
    skgru_version: str
    quick: bool
    wall_time_s: float
    machine: dict
    settings: dict
    memory: object
    adding: object
    motion_data: MotionData
    motion: object
    targets: dict
    figures: dict


def markdown(report):
    """report.md's text, one section after another."""
    parts = [
        sections.header(report),
        sections.claims(report),
        sections.long_term_dependencies(report),
        sections.quality_targets(report),
        sections.memory_task(report),
        sections.lag_sweep(report),
        sections.adding_problem(report),
        motion_sections.motion(report),
        sections.files(report),
    ]
    return "\n".join(line for part in parts for line in part)


def write(report, out_dir):
    """Write report.json and report.md into ``out_dir``; returns their paths."""
    json_path = os.path.join(out_dir, "report.json")
    md_path = os.path.join(out_dir, "report.md")
    with open(json_path, "w", encoding="utf-8") as f:
        json.dump(to_json(report), f, indent=2, sort_keys=False)
        f.write("\n")
    with open(md_path, "w", encoding="utf-8") as f:
        f.write(markdown(report))
    return md_path, json_path
