"""Reproduce Pezeshki (2015) from one command: ``skgru reproduce``.

The memory task and the adding problem (no data needed) and, with the MIT
walking file, next-frame prediction and generation of walking by the
benchmark protocol, against baselines; the figures, DIR/report.md and
DIR/report.json.
"""

from .runner import candidate_paths, find_mit_walking, reproduce

__all__ = ["candidate_paths", "find_mit_walking", "reproduce"]
