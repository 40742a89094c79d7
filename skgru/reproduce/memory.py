"""The paper's memory task, and how far beyond it each cell remembers.

Section 4.1 of Pezeshki (2015): two uniform inputs, the target at step t is
``x[t - 3, 0] + x[t - 5, 1]``, 100 sequences of 20 steps, 7 hidden units. The
paper shows a GRU fitting it and a tanh RNN failing. Here both cells (and both
GRU formulations) are trained with Adam, this package's default, and with
plain SGD, the optimiser of the paper's time. Then the lag is pushed further
back: at lag L the network must hold the last L values of an input, so the
sweep measures how many values a few units can hold (a delay line), not how
far back a dependency can reach; :mod:`skgru.reproduce.adding` tests that.
"""

from dataclasses import dataclass, field

import numpy as np

from ..datasets import make_memory_task
from .fitting import MODELS, RUN_PARAMS, fit_quietly, make_model, run_tasks
from .results import NOT_IN_REPORT, SeedSummary

#: Optimisers compared, by their stable key: (label, estimator parameters).
SOLVERS = {
    # Adam has no momentum parameter; 0.9 is written down so that nothing is left
    # to the estimator's defaults.
    "adam": ("Adam, lr 0.01", {"solver": "adam", "learning_rate_init": 0.01, "momentum": 0.9}),
    "sgd": (
        "plain SGD, lr 0.1, no momentum",
        {"solver": "sgd", "learning_rate_init": 0.1, "momentum": 0.0},
    ),
}

# Every other parameter of the regressors, so that the experiment does not
# move when their defaults do. Training stops when the loss has not improved
# by 1e-4 for 10 epochs.
_TRAINING_PARAMS = {
    "num_layers": 1,
    "learning_rate": "constant",
    "loss": "squared_error",
    "epsilon": 1.0,
    "n_components": 5,
    "error_model": "independent",
    "tol": 1e-4,
    "n_iter_no_change": 10,
    "early_stopping": False,
    "validation_fraction": 0.1,
    "max_grad_norm": 1.0,
    "alpha": 0.0,
    "window_length": None,
    "window_stride": None,
    "burn_in": 0,
    "residual": False,
    "mean_reversion": 0.0,
    "calibrate_std": False,
    "input_differences": False,
    "input_noise": 0.0,
    "rollout_steps": 0,
    "rollout_weight": 1.0,
    "rollout_noise_scale": 0.0,
    "rollout_noise_correlation": 0.0,
    "ema_momentum": 0.0,
    **RUN_PARAMS,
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
    training_params: dict = field(default_factory=lambda: dict(_TRAINING_PARAMS))

    @classmethod
    def quick(cls):
        return cls(
            n_sequences=20,
            max_iter=4,
            sweep_lags=(5, 10),
            sweep_seeds=(0,),
            sweep_steps_after_lag=5,
        )

    def estimator_params(self, solver):
        """Every parameter of a regressor trained with ``solver`` (a SOLVERS key)."""
        return {
            "hidden_size": self.hidden_size,
            "max_iter": self.max_iter,
            "batch_size": self.batch_size,
            **self.training_params,
            **SOLVERS[solver][1],
        }


@dataclass(frozen=True)
class FitScores:
    """One fit on the memory task: R^2 on its training and held-out draws, and epochs."""

    train_r2: float
    heldout_r2: float
    n_iter: int


@dataclass
class MemoryExample:
    """The first held-out sequence of the paper's task, and each fit's output (figure 4)."""

    inputs: np.ndarray
    target: np.ndarray
    #: (solver, model) -> the prediction, one value per step.
    outputs: dict


@dataclass
class MemoryResult:
    """The memory experiments, as the report reads them.

    ``paper_task[solver][model]`` is a :class:`FitScores`;
    ``lag_sweep[solver][model][lag]`` a :class:`~skgru.reproduce.results.SeedSummary`
    of held-out R^2; ``finding`` a sentence on the optimiser question.
    """

    paper_task: dict
    lag_sweep: dict
    finding: str
    example: MemoryExample = field(metadata=NOT_IN_REPORT)


def sweep_task_lags(lag):
    """The two lags of the sweep's task at depth ``lag``: the paper's 3:5 ratio."""
    return (max(1, round(3 * lag / 5)), lag)


def fit_and_score(
    model, solver, settings, lags, n_timesteps, train_seed, heldout_seed, example=False
):
    """Train on one draw of the task and score on a draw of another seed.

    Returns
    -------
    scores : FitScores
    output : ndarray of shape (n_timesteps,) or None
        With ``example``, the prediction for the first held-out sequence.
    """
    X, y = make_memory_task(settings.n_sequences, n_timesteps, lags=lags, random_state=train_seed)
    X_new, y_new = make_memory_task(
        settings.n_sequences, n_timesteps, lags=lags, random_state=heldout_seed
    )
    estimator = make_model(model, settings.estimator_params(solver), train_seed)
    fit_quietly(estimator, X, y)
    scores = FitScores(
        train_r2=float(estimator.score(X, y)),
        heldout_r2=float(estimator.score(X_new, y_new)),
        n_iter=int(estimator.n_iter_),
    )
    output = estimator.predict(X_new[:1])[0, :, 0] if example else None
    return scores, output


def paper_task(settings, *, n_jobs=1, progress=None):
    """The paper's setting: every model with every solver, train and held-out R^2.

    Returns
    -------
    scores : dict
        ``scores[solver][model]``, a :class:`FitScores`.
    example : MemoryExample
        The first held-out sequence and each fit's prediction (figure 4).
    """
    pairs = [(solver, model) for solver in settings.solvers for model in settings.models]
    tasks = [
        dict(
            model=model,
            solver=solver,
            settings=settings,
            lags=settings.lags,
            n_timesteps=settings.n_timesteps,
            train_seed=settings.train_seed,
            heldout_seed=settings.heldout_seed,
            example=True,
        )
        for solver, model in pairs
    ]
    fits = run_tasks(fit_and_score, tasks, n_jobs, progress)
    X_new, y_new = make_memory_task(
        settings.n_sequences,
        settings.n_timesteps,
        lags=settings.lags,
        random_state=settings.heldout_seed,
    )
    scores = {solver: {} for solver in settings.solvers}
    outputs = {}
    for (solver, model), (fit, output) in zip(pairs, fits):
        scores[solver][model] = fit
        outputs[(solver, model)] = output
    return scores, MemoryExample(inputs=X_new[0], target=y_new[0, :, 0], outputs=outputs)


def lag_sweep(settings, *, n_jobs=1, progress=None):
    """Held-out R^2 against the lag, for every model, solver and seed.

    At lag L the task is ``x[t - round(3L/5), 0] + x[t - L, 1]`` over
    sequences of ``max(n_timesteps, L + sweep_steps_after_lag)`` steps
    (L = 5 is the paper's task).

    Returns
    -------
    results : dict
        ``results[solver][model][lag]``, a
        :class:`~skgru.reproduce.results.SeedSummary` of the held-out R^2 of
        each seed.
    """
    keys, tasks = [], []
    for lag in settings.sweep_lags:
        n_timesteps = max(settings.n_timesteps, lag + settings.sweep_steps_after_lag)
        for solver in settings.solvers:
            for model in settings.models:
                for seed in settings.sweep_seeds:
                    keys.append((solver, model, lag))
                    tasks.append(
                        dict(
                            model=model,
                            solver=solver,
                            settings=settings,
                            lags=sweep_task_lags(lag),
                            n_timesteps=n_timesteps,
                            train_seed=seed,
                            heldout_seed=seed + 1000,
                        )
                    )
    fits = run_tasks(fit_and_score, tasks, n_jobs, progress)
    values = {}
    for key, (fit, _) in zip(keys, fits):
        values.setdefault(key, []).append(fit.heldout_r2)
    results = {solver: {model: {} for model in settings.models} for solver in settings.solvers}
    for (solver, model, lag), r2 in values.items():
        results[solver][model][lag] = SeedSummary.of(r2)
    return results


def n_paper_fits(settings):
    """How many fits :func:`paper_task` runs, for a progress bar."""
    return len(settings.solvers) * len(settings.models)


def n_sweep_fits(settings):
    """How many fits :func:`lag_sweep` runs, for a progress bar."""
    return n_paper_fits(settings) * len(settings.sweep_lags) * len(settings.sweep_seeds)
