"""Hyper-parameter search of an skgru pipeline on a Dask cluster.

scikit-learn runs the candidates of a search through joblib, and joblib's
backend for a cluster is Dask: wrapping ``search.fit`` in
``joblib.parallel_backend("dask")`` sends every (candidate, fold) fit to the
cluster's workers, with no change to the estimator or the search.

Run it as a script (it needs ``pip install "skgru[dask]"``)::

    python examples/dask_tuning.py                      # a local cluster, 2 workers
    python examples/dask_tuning.py --workers 4
    python examples/dask_tuning.py --scheduler tcp://10.0.0.5:8786
    python examples/dask_tuning.py --quick --check-local

``--check-local`` runs the same search on this machine as well and checks
that both give the same best parameters and the same scores.

It is not part of the documentation's gallery, which cannot start clusters.
"""

import argparse
import time
import warnings

import joblib
import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline

from skgru import GRUSequenceRegressor
from skgru.preprocessing import MocapNormalizer


def make_sequences(n_sequences=48, n_timesteps=60, random_state=0):
    """Noisy oscillations of random phase and frequency, 3 channels each."""
    rng = np.random.RandomState(random_state)
    phase = rng.uniform(0, 2 * np.pi, size=(n_sequences, 1))
    speed = rng.uniform(0.15, 0.35, size=(n_sequences, 1))
    angle = phase + speed * np.arange(n_timesteps)
    X = np.stack([np.sin(angle), np.cos(angle), np.sin(2 * angle)], axis=-1)
    return X + 0.05 * rng.normal(size=X.shape)


def make_search(quick=False):
    """A grid search over a normalizer + GRU pipeline, scored by next-step R^2."""
    model = GRUSequenceRegressor(
        max_iter=10 if quick else 60,
        # One torch thread per fit: a worker runs one fit per Dask thread, so
        # the cores are shared out by Dask (threads_per_worker), not by torch.
        n_threads=1,
        random_state=0,
    )
    pipeline = Pipeline([("normalize", MocapNormalizer()), ("gru", model)])
    grid = {
        "gru__hidden_size": [4, 8] if quick else [4, 8, 16],
        "gru__learning_rate_init": [0.01, 0.03] if quick else [0.003, 0.01, 0.03],
    }
    # No `scoring`: with y=None the default is the pipeline's own score, the
    # next-step R^2. A string scorer such as "neg_mean_squared_error" needs a y
    # and scores every candidate NaN here.
    return GridSearchCV(pipeline, grid, cv=3)


def run_on_dask(client, X, quick=False):
    """Fit the search with every candidate fit sent to ``client``'s workers."""
    search = make_search(quick)
    with joblib.parallel_backend("dask"):
        search.fit(X)
    return search


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scheduler", help="address of a running Dask scheduler")
    parser.add_argument(
        "--workers", type=int, default=2, help="worker processes of the local cluster (default 2)"
    )
    parser.add_argument("--quick", action="store_true", help="a small grid, few epochs")
    parser.add_argument(
        "--check-local",
        action="store_true",
        help="also run the search here and compare the results",
    )
    args = parser.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        # One thread per worker process: each worker runs one fit at a time,
        # and each fit one torch thread, so nothing oversubscribes the cores.
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = Client(cluster)

    X = make_sequences()
    warnings.simplefilter("ignore", ConvergenceWarning)
    try:
        print(f"cluster: {len(client.scheduler_info()['workers'])} worker(s)")
        start = time.perf_counter()
        search = run_on_dask(client, X, args.quick)
        print(f"search on Dask: {time.perf_counter() - start:.1f} s")
        print(f"best parameters: {search.best_params_}")
        print(f"best next-step R^2 (cross-validated): {search.best_score_:.4f}")

        if args.check_local:
            start = time.perf_counter()
            local = make_search(args.quick).fit(X)
            print(f"same search here: {time.perf_counter() - start:.1f} s")
            same_params = local.best_params_ == search.best_params_
            same_scores = np.allclose(
                local.cv_results_["mean_test_score"],
                search.cv_results_["mean_test_score"],
                rtol=0,
                atol=1e-12,
            )
            print(f"same best parameters: {same_params}; same scores: {same_scores}")
            if not (same_params and same_scores):
                raise SystemExit("the Dask and local searches differ")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return search


# The guard matters: Dask starts its workers as new processes that import this
# script, and they must not start clusters of their own.
if __name__ == "__main__":
    main()
