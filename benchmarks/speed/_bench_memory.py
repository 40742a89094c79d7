"""Peak memory of ``predict`` and ``sample`` on long sequences, one fresh process per run.

Each run is keyed by a :class:`Run`; the measurement itself is
:mod:`benchmarks.speed._memory`, started as its own process so that the peaks of
earlier calls stay out.
"""

import contextlib
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

from . import _memory
from ._results import Measured

NAME = "memory"
# The project root, from which ``python -m benchmarks.speed._memory`` imports.
ROOT = Path(__file__).resolve().parents[2]
METHODS = ("predict", "sample")


class Run(NamedTuple):
    """One memory measurement: the call and the size of its input."""

    method: str
    n_sequences: int
    length: int


def _measure_one(path, run, in_process):
    args = [
        str(path),
        "--method",
        run.method,
        "--n",
        str(run.n_sequences),
        "--length",
        str(run.length),
    ]
    if in_process:
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            _memory.main(args)
        text = printed.getvalue()
    else:
        command = [sys.executable, "-m", "benchmarks.speed._memory", *args]
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"memory measurement {command} failed:\n{done.stderr}")
        text = done.stdout
    return json.loads(text.strip().splitlines()[-1])


def measure(sizes):
    """Measure every run of ``sizes.memory_runs``.

    Quick mode measures in this process instead (its numbers mean nothing),
    through the same command line, to skip the start of new processes.
    """
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "model.pkl"
        _memory.save_model(path, hidden_size=sizes.hidden_w2)
        runs = [_measure_one(path, Run(*run), sizes.memory_in_process) for run in sizes.memory_runs]
    return Measured(info={"runs": runs})


def summarise(measured, summary):
    """Per call: the working memory of its longest run may not grow with the length.

    The longest run is compared with the longest shorter run on as many
    sequences; a call measured at one length only has no target.
    """
    by_run = {Run(m["method"], m["n_sequences"], m["length"]): m for m in measured.info["runs"]}
    for method in METHODS:
        runs = [run for run in by_run if run.method == method]
        if len(runs) < 2:
            continue
        longest = max(runs, key=lambda run: (run.n_sequences, run.length))
        shorter = [
            run
            for run in runs
            if run.n_sequences == longest.n_sequences and run.length < longest.length
        ]
        if not shorter:
            continue
        short = max(shorter, key=lambda run: run.length)
        # Bounded: ten times the frames may not need more than 1.5x the
        # working memory, plus 8 MiB of allocator slack.
        limit = 1.5 * by_run[short]["working_bytes"] + 8 * 2**20
        summary.target(
            f"{method}: working memory at {longest.length} frames, "
            f"MiB (limit 1.5 x {short.length} frames + 8 MiB)",
            by_run[longest]["working_bytes"] / 2**20,
            limit / 2**20,
        )
