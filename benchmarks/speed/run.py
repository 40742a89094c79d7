"""Time skgru against the torch loop a user would write, and against skorch.

Usage::

    python -m benchmarks.speed.run [--quick] [--out DIR] [--repeats N]

Writes ``DIR/benchmarks.json`` (every timing, the machine, the versions and
thread settings) and ``DIR/benchmarks.md`` (the table), and prints the table.
The default ``DIR`` is ``benchmarks/results/``. ``--quick`` runs every
benchmark at tiny sizes, to check that the command works, not to measure.

Every comparison runs in one process, its cases interleaved round by round,
and reports medians; the targets are ratios between cases of one run, so they
hold on any machine as long as the machine does not change within the run.
"""

import argparse
import sys
import time
from dataclasses import asdict
from pathlib import Path

import torch

from .._output import jsonable
from . import (
    _bench_fit,
    _bench_grid_search,
    _bench_memory,
    _bench_sample,
    _bench_threads,
    _bench_windows,
)
from . import _workloads as work
from ._machine import environment, load_average
from ._report import write
from ._results import Summary, records

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "results"
# Each benchmark is a module with NAME, measure(sizes) -> Measured and
# summarise(measured, summary); they run, and fill the table, in this order.
BENCHMARKS = (
    _bench_fit,
    _bench_sample,
    _bench_windows,
    _bench_threads,
    _bench_grid_search,
    _bench_memory,
)


def _measure_all(sizes):
    """Every benchmark's :class:`~benchmarks.speed._results.Measured` and its seconds, by name."""
    measured, seconds = {}, {}
    previous_threads = torch.get_num_threads()
    # One thread, as skgru's default: for these model sizes more threads only
    # add synchronisation, and the baselines run under the same setting.
    torch.set_num_threads(1)
    try:
        env = environment()
        for bench in BENCHMARKS:
            t0 = time.perf_counter()
            measured[bench.NAME] = bench.measure(sizes)
            seconds[bench.NAME] = time.perf_counter() - t0
    finally:
        torch.set_num_threads(previous_threads)
    return env, measured, seconds


def _details(measured):
    """What the benchmarks measured besides timings, under the JSON's keys."""
    return {
        "steps": {
            "fit": measured["fit"].info["steps"],
            "long_sequence": measured["long_sequence"].info["steps"],
            "sample_n_steps": measured["sample"].info["n_steps"],
        },
        "gemm_peak_flops": measured["sample"].info["gemm_peak_flops"],
        "grid_search": measured["grid_search"].info,
        "memory": measured["memory"].info["runs"],
    }


def run(quick=False, out=DEFAULT_OUT, repeats=None):
    """Run every benchmark; write and return the results and the table."""
    sizes = work.QUICK if quick else work.FULL
    if repeats is not None:
        sizes = work.Sizes(**{**asdict(sizes), "repeats": repeats})
    started = time.perf_counter()
    env, measured, seconds = _measure_all(sizes)
    summary = Summary()
    for bench in BENCHMARKS:
        bench.summarise(measured[bench.NAME], summary)
    env["load_average_at_end"] = load_average()
    result = jsonable(
        {
            "mode": "quick" if quick else "full",
            "environment": env,
            "sizes": asdict(sizes),
            "elapsed_s": time.perf_counter() - started,
            "section_seconds": seconds,
            "timings": {name: records(m.times) for name, m in measured.items() if m.times},
            **_details(measured),
            "rows": summary.rows,
            "targets": summary.targets,
        }
    )
    return result, write(result, Path(out))


def main(argv=None):
    """The command line: run, write, print the table; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.speed.run", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="tiny sizes: checks that everything runs, measures nothing",
    )
    parser.add_argument(
        "--out", default=str(DEFAULT_OUT), help="folder for benchmarks.json and benchmarks.md"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="interleaved rounds per comparison (default 7, quick 1)",
    )
    args = parser.parse_args(argv)
    _, table = run(quick=args.quick, out=args.out, repeats=args.repeats)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
