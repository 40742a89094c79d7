"""Interleaved timing: every case runs once per round, rounds repeat.

Running the cases of a comparison in turn, rather than each one's repeats in a
block, spreads drifts of the machine (another process starting, frequency
changes) over all of them, so their ratio stays fair even when the absolute
times move. The order rotates from round to round, so that no case always
runs first, or always after the same other case. Wall-clock time is what
the targets use; the process's CPU time is kept beside it, since on a shared
machine it is less disturbed by others.
"""

import statistics
import time


def interleaved(cases, repeats, warmup=True):
    """Time each callable of ``cases`` ``repeats`` times, interleaved.

    Parameters
    ----------
    cases : dict of hashable to callable
        Each callable, keyed by its :class:`benchmarks.speed._results.Case`, is
        called with no argument; what it returns is ignored.
    repeats : int
        Rounds; every round calls every case once, round r starting with the
        r-th case (modulo their number) and going on in the given order.
    warmup : bool, default=True
        Call every case once before the first round, so one-off costs (lazy
        imports, worker start-up, allocator growth) stay out of the medians;
        that first call's time is kept as ``first_wall`` and ``first_cpu``.

    Returns
    -------
    dict of hashable to dict
        ``{"wall": [...], "cpu": [...]}`` in seconds per key, one value per
        round, plus their medians ``wall_median`` and ``cpu_median``.
    """
    times = {name: {"wall": [], "cpu": []} for name in cases}
    if warmup:
        for name, run in cases.items():
            times[name]["first_wall"], times[name]["first_cpu"] = once(run)
    items = list(cases.items())
    for round_ in range(repeats):
        shift = round_ % len(items)
        for name, run in items[shift:] + items[:shift]:
            cpu0, wall0 = time.process_time(), time.perf_counter()
            run()
            wall = time.perf_counter() - wall0
            times[name]["wall"].append(wall)
            times[name]["cpu"].append(time.process_time() - cpu0)
    for entry in times.values():
        entry["wall_median"] = statistics.median(entry["wall"])
        entry["cpu_median"] = statistics.median(entry["cpu"])
    return times


def once(run):
    """Wall-clock and CPU seconds of a single call of ``run``."""
    cpu0, wall0 = time.process_time(), time.perf_counter()
    run()
    return time.perf_counter() - wall0, time.process_time() - cpu0
