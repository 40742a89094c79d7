"""The paper's memory task, and how far beyond it each cell remembers.

Section 4.1 of Pezeshki (2015): two uniform inputs, the target at step t is
``x[t - 3, 0] + x[t - 5, 1]``, 100 sequences of 20 steps, 7 hidden units. The
paper shows a GRU fitting it and a tanh RNN failing. Here both cells (and both
GRU formulations) are trained with Adam, this package's default, and with
plain SGD, the optimiser of the paper's time; then the lag is pushed further
back to find where each cell stops remembering.
"""

import warnings
from dataclasses import dataclass, field

import numpy as np
from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning

from ..datasets import make_memory_task
from ..regressors import GRUSequenceRegressor, TanhSequenceRegressor

#: The recurrent models compared, by their stable key: (label, class, parameters).
MODELS = {
    "gru_reset_after": ("GRU, reset after (torch's nn.GRU)", GRUSequenceRegressor,
                        {"reset_after": True}),
    "gru_reset_before": ("GRU, reset before (the paper's)", GRUSequenceRegressor,
                         {"reset_after": False}),
    "tanh": ("tanh RNN", TanhSequenceRegressor, {}),
}

#: Optimisers compared, by their stable key: (label, estimator parameters).
SOLVERS = {
    "adam": ("Adam, lr 0.01", {"solver": "adam", "learning_rate_init": 0.01}),
    "sgd": ("plain SGD, lr 0.1, no momentum",
            {"solver": "sgd", "learning_rate_init": 0.1, "momentum": 0.0}),
}


@dataclass(frozen=True)
class MemorySettings:
    """What the memory experiments train, and for how long.

    The defaults are the full run; :meth:`quick` is a small version that
    exercises every stage.
    """

    n_sequences: int = 100
    n_timesteps: int = 20
    lags: tuple = (3, 5)
    hidden_size: int = 7
    max_iter: int = 300
    batch_size: int = 20
    train_seed: int = 0
    heldout_seed: int = 1
    sweep_lags: tuple = (5, 10, 20, 40)
    sweep_seeds: tuple = (0, 1, 2)
    # Steps scored after the longest lag, so every sequence has lag + this many.
    sweep_steps_after_lag: int = 10
    solvers: tuple = ("adam", "sgd")
    models: tuple = field(default=tuple(MODELS))

    @classmethod
    def quick(cls):
        return cls(n_sequences=20, max_iter=4, sweep_lags=(5, 10), sweep_seeds=(0,),
                   sweep_steps_after_lag=5)


def sweep_task_lags(lag):
    """The two lags of the sweep's task at depth ``lag``: the paper's 3:5 ratio."""
    return (max(1, round(3 * lag / 5)), lag)


def make_model(model, solver, settings, random_state):
    """An unfitted regressor: ``model`` and ``solver`` are keys of MODELS and SOLVERS."""
    _, cls, params = MODELS[model]
    return cls(
        settings.hidden_size,
        max_iter=settings.max_iter,
        batch_size=settings.batch_size,
        random_state=random_state,
        **params,
        **SOLVERS[solver][1],
    )


def _fit_quietly(model, X, y):
    # Stopping at max_iter is the protocol here, not a problem to warn about.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(X, y)


def fit_and_score(model, solver, settings, lags, n_timesteps, train_seed, heldout_seed,
                  example=False):
    """Train on one draw of the task and score on a draw of another seed.

    Returns
    -------
    result : dict
        ``train_r2``, ``heldout_r2`` and ``n_iter``; with ``example``, also
        ``output``, the prediction for the first held-out sequence.
    """
    X, y = make_memory_task(settings.n_sequences, n_timesteps, lags=lags,
                            random_state=train_seed)
    X_new, y_new = make_memory_task(settings.n_sequences, n_timesteps, lags=lags,
                                    random_state=heldout_seed)
    estimator = _fit_quietly(make_model(model, solver, settings, train_seed), X, y)
    result = {
        "train_r2": float(estimator.score(X, y)),
        "heldout_r2": float(estimator.score(X_new, y_new)),
        "n_iter": int(estimator.n_iter_),
    }
    if example:
        result["output"] = estimator.predict(X_new[:1])[0, :, 0]
    return result


def _run(tasks, n_jobs, progress):
    """Run ``fit_and_score`` on each task's arguments, in parallel processes."""
    if n_jobs == 1:
        results = []
        for task in tasks:
            results.append(fit_and_score(**task))
            if progress is not None:
                progress.update(1)
        return results
    parallel = Parallel(n_jobs=n_jobs, return_as="generator")
    results = []
    for result in parallel(delayed(fit_and_score)(**task) for task in tasks):
        results.append(result)
        if progress is not None:
            progress.update(1)
    return results


def paper_task(settings, *, n_jobs=1, progress=None):
    """The paper's setting: every model with every solver, train and held-out R^2.

    Returns
    -------
    results : dict
        ``results["scores"][solver][model]`` holds ``train_r2``,
        ``heldout_r2`` and ``n_iter``; ``results["example"]`` holds the first
        held-out sequence's ``inputs`` and ``target`` and, under
        ``outputs[(solver, model)]``, each fit's prediction (figure 4).
    """
    pairs = [(solver, model) for solver in settings.solvers for model in settings.models]
    tasks = [
        dict(model=model, solver=solver, settings=settings, lags=settings.lags,
             n_timesteps=settings.n_timesteps, train_seed=settings.train_seed,
             heldout_seed=settings.heldout_seed, example=True)
        for solver, model in pairs
    ]
    fits = _run(tasks, n_jobs, progress)
    X_new, y_new = make_memory_task(settings.n_sequences, settings.n_timesteps,
                                    lags=settings.lags, random_state=settings.heldout_seed)
    scores = {solver: {} for solver in settings.solvers}
    outputs = {}
    for (solver, model), fit in zip(pairs, fits):
        outputs[(solver, model)] = fit.pop("output")
        scores[solver][model] = fit
    return {
        "scores": scores,
        "example": {"inputs": X_new[0], "target": y_new[0, :, 0], "outputs": outputs},
    }


def lag_sweep(settings, *, n_jobs=1, progress=None):
    """Held-out R^2 against the lag, for every model, solver and seed.

    At lag L the task is ``x[t - round(3L/5), 0] + x[t - L, 1]`` over
    sequences of ``max(n_timesteps, L + sweep_steps_after_lag)`` steps
    (L = 5 is the paper's task).

    Returns
    -------
    results : dict
        ``results[solver][model][str(lag)]`` holds ``values`` (one held-out
        R^2 per seed), ``mean`` and ``std``.
    """
    keys, tasks = [], []
    for lag in settings.sweep_lags:
        n_timesteps = max(settings.n_timesteps, lag + settings.sweep_steps_after_lag)
        for solver in settings.solvers:
            for model in settings.models:
                for seed in settings.sweep_seeds:
                    keys.append((solver, model, lag))
                    tasks.append(dict(
                        model=model, solver=solver, settings=settings,
                        lags=sweep_task_lags(lag), n_timesteps=n_timesteps,
                        train_seed=seed, heldout_seed=seed + 1000,
                    ))
    fits = _run(tasks, n_jobs, progress)
    values = {}
    for key, fit in zip(keys, fits):
        values.setdefault(key, []).append(fit["heldout_r2"])
    results = {solver: {model: {} for model in settings.models} for solver in settings.solvers}
    for (solver, model, lag), r2 in values.items():
        results[solver][model][str(lag)] = {
            "values": r2, "mean": float(np.mean(r2)), "std": float(np.std(r2)),
        }
    return results


def n_fits(settings):
    """How many fits :func:`paper_task` and :func:`lag_sweep` run, for a progress bar."""
    per_setting = len(settings.solvers) * len(settings.models)
    return per_setting * (1 + len(settings.sweep_lags) * len(settings.sweep_seeds))
