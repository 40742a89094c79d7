"""GridSearchCV over W1: ``n_jobs=2`` (joblib's worker processes) against ``n_jobs=1``."""

import joblib
import torch
from sklearn.model_selection import GridSearchCV

from skgru import GRUSequenceRegressor

from . import _workloads as work
from ._results import Case, Measured, ratio
from ._timing import interleaved, once

NAME = "grid_search"
WORKLOAD = "GridSearchCV W1"
GRID = {"hidden_size": [6, 7], "learning_rate_init": [0.01, 0.03]}


def _jobs(n):
    return Case(WORKLOAD, "skgru", "gru", f"n_jobs={n}")


def measure(sizes):
    """Time both searches interleaved, after one cold ``n_jobs=2`` call."""
    X, y = work.memory_task(sizes.w1_sequences)
    estimator = work.skgru_regressor(GRUSequenceRegressor, 7, 20, sizes.grid_epochs)

    def search(n_jobs):
        def fit():
            with joblib.parallel_backend(sizes.grid_backend):
                GridSearchCV(estimator, GRID, cv=sizes.grid_cv, n_jobs=n_jobs).fit(X, y)

        return work.quiet(fit)

    cold_wall, _ = once(search(2))
    # What a worker starts with, before skgru sets its own threads.
    with joblib.parallel_backend(sizes.grid_backend):
        worker_threads = joblib.Parallel(n_jobs=2)(
            joblib.delayed(torch.get_num_threads)() for _ in range(2)
        )
    times = interleaved({_jobs(1): search(1), _jobs(2): search(2)}, sizes.repeats)
    n_fits = len(GRID["hidden_size"]) * len(GRID["learning_rate_init"]) * sizes.grid_cv
    return Measured(
        times,
        {
            "first n_jobs=2 call, wall s": cold_wall,
            "backend": sizes.grid_backend,
            "torch threads in a fresh joblib worker": worker_threads,
            "n_candidates x folds": n_fits,
        },
    )


def summarise(measured, summary):
    """One row and one target: two jobs against one, in wall-clock time only.

    The workers' CPU time is not this process's, so a CPU ratio would mislead.
    """
    times, info = measured.times, measured.info
    summary.compare(
        "GridSearchCV on W1",
        "n_jobs=2 / n_jobs=1",
        times,
        _jobs(2),
        _jobs(1),
        baseline_name="n_jobs=1",
        cpu=False,
        note=f"{info['n_candidates x folds']} fits, {info['backend']} backend; "
        f"first n_jobs=2 call {info['first n_jobs=2 call, wall s']:.2f} s "
        "(with worker start-up)",
    )
    summary.target("GridSearchCV W1: n_jobs=2 / n_jobs=1", ratio(times, _jobs(2), _jobs(1)), 1.0)
