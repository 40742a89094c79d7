"""The adding problem: how far back each cell can carry two numbers.

The paper's first claim is that a GRU captures long-term dependencies that a
tanh RNN cannot. Its memory task does not test that (with 7 units the tanh
RNN fits it too). The adding problem of Hochreiter and Schmidhuber (1997),
used by Le et al. (2015) and Arjovsky et al. (2016) to compare recurrent
cells, does: each sequence has T uniform values and a marker channel that
flags two of them, one in each half, and the target, once at the end, is
their sum. Only two numbers must be remembered whatever T is, so what grows
with T is how far back they lie. Every cell has the same units and the same
training budget at every T; each fit is scored on sequences drawn with
another seed, by R^2 and by its mean squared error over that of always
predicting the training mean (which scores 1.0).
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..datasets import make_adding_problem
from . import findings
from .fitting import MODELS, RUN_PARAMS, fit_quietly, make_model, run_tasks
from .results import SeedSummary

# Every parameter of the regressors, so that the experiment does not move when
# their defaults do. The number of epochs is the budget: no early stop, since
# at long T the loss stays flat for many epochs before the network finds the
# markers, and a stop on no progress would end training there.
_ESTIMATOR_PARAMS = {
    "hidden_size": 8,
    "num_layers": 1,
    "solver": "adam",
    "learning_rate_init": 0.01,
    "learning_rate": "constant",
    # Unused by Adam; written down so that nothing is left to the defaults.
    "momentum": 0.9,
    "max_iter": 30,
    "batch_size": 32,
    "tol": 1e-4,
    "n_iter_no_change": 30,
    "early_stopping": False,
    "validation_fraction": 0.1,
    "max_grad_norm": 1.0,
    "alpha": 0.0,
    # One target per sequence: whole sequences train, never windows.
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
    "loss": "squared_error",
    "epsilon": 1.0,
    "n_components": 5,
    "error_model": "independent",
    **RUN_PARAMS,
}


@dataclass(frozen=True)
class AddingSettings:
    """What the adding experiment trains, and for how long.

    The defaults are the full run; :meth:`quick` is a small version that
    exercises every stage.
    """

    lengths: tuple = (25, 50, 100, 200, 400)
    seeds: tuple = (0, 1, 2)
    n_train: int = 1000
    n_heldout: int = 500
    # The held-out draw of seed s is seeded with s + heldout_offset.
    heldout_offset: int = 1000
    models: tuple = tuple(MODELS)
    estimator_params: dict = field(default_factory=lambda: dict(_ESTIMATOR_PARAMS))

    @classmethod
    def quick(cls):
        params = dict(_ESTIMATOR_PARAMS, hidden_size=8, max_iter=2, n_iter_no_change=2)
        return cls(lengths=(10, 20), seeds=(0,), n_train=64, n_heldout=32, estimator_params=params)


@dataclass(frozen=True)
class AddingFit:
    """One fit on the adding problem at one length and seed.

    When the training diverged (its loss became NaN or infinite), the scores
    are NaN and ``diverged`` is True.
    """

    train_r2: float
    heldout_r2: float
    #: Held-out MSE over that of always predicting the training targets' mean.
    heldout_nmse: float
    fit_time_s: float
    diverged: bool = False


@dataclass
class AddingResult:
    """The adding experiment, as the report reads it.

    Each of ``heldout_r2``, ``heldout_nmse``, ``train_r2`` and ``fit_time_s``
    maps a model key and a length T to a
    :class:`~skgru.reproduce.results.SeedSummary` over the seeds.
    """

    lengths: tuple
    heldout_r2: dict
    heldout_nmse: dict
    train_r2: dict
    fit_time_s: dict
    #: Model key -> T -> how many of the seeds' fits diverged.
    diverged: dict
    finding: findings.AddingFinding


def _fit_or_diverge(estimator, X, y):
    """Fit; False if the training diverged, which is a result here, not an error."""
    try:
        fit_quietly(estimator, X, y)
    except ValueError as exc:
        if not str(exc).startswith("Training diverged"):
            raise
        return False
    return True


def fit_and_score(model, settings, n_timesteps, seed):
    """Train one model on one draw of length ``n_timesteps``; score it on another.

    Returns
    -------
    fit : AddingFit
    """
    X, y = make_adding_problem(settings.n_train, n_timesteps, random_state=seed)
    X_new, y_new = make_adding_problem(
        settings.n_heldout, n_timesteps, random_state=seed + settings.heldout_offset
    )
    estimator = make_model(model, settings.estimator_params, seed)
    start = time.perf_counter()
    trained = _fit_or_diverge(estimator, X, y)
    fit_time = time.perf_counter() - start
    if not trained:
        nan = float("nan")
        return AddingFit(
            train_r2=nan, heldout_r2=nan, heldout_nmse=nan, fit_time_s=fit_time, diverged=True
        )
    trivial_mse = np.mean((y_new - y.mean()) ** 2)
    mse = np.mean((estimator.predict(X_new) - y_new) ** 2)
    return AddingFit(
        train_r2=float(estimator.score(X, y)),
        heldout_r2=float(estimator.score(X_new, y_new)),
        heldout_nmse=float(mse / trivial_mse),
        fit_time_s=fit_time,
    )


def n_fits(settings):
    """How many fits :func:`run` runs, for a progress bar."""
    return len(settings.models) * len(settings.lengths) * len(settings.seeds)


def _summaries(keys, fits, name, settings):
    values = {}
    for (model, length, _), fit in zip(keys, fits):
        values.setdefault((model, length), []).append(getattr(fit, name))
    return {
        model: {length: SeedSummary.of(values[model, length]) for length in settings.lengths}
        for model in settings.models
    }


def run(settings, *, n_jobs=1, progress=None):
    """Held-out R^2 and normalised MSE against T, for every model and seed.

    Parameters
    ----------
    settings : AddingSettings
    n_jobs : int, default=1
        Processes for the independent fits (each uses one torch thread).
    progress : tqdm bar or None, default=None
        Advanced by one as each fit ends.

    Returns
    -------
    result : AddingResult
    """
    # The longest fits go first, so that parallel workers finish together.
    keys = [
        (model, length, seed)
        for length in sorted(settings.lengths, reverse=True)
        for model in settings.models
        for seed in settings.seeds
    ]
    tasks = [
        dict(model=model, settings=settings, n_timesteps=length, seed=seed)
        for model, length, seed in keys
    ]
    fits = run_tasks(fit_and_score, tasks, n_jobs, progress)
    heldout_r2 = _summaries(keys, fits, "heldout_r2", settings)
    diverged = {model: {length: 0 for length in settings.lengths} for model in settings.models}
    for (model, length, _), fit in zip(keys, fits):
        diverged[model][length] += int(fit.diverged)
    return AddingResult(
        lengths=tuple(settings.lengths),
        heldout_r2=heldout_r2,
        heldout_nmse=_summaries(keys, fits, "heldout_nmse", settings),
        train_r2=_summaries(keys, fits, "train_r2", settings),
        fit_time_s=_summaries(keys, fits, "fit_time_s", settings),
        diverged=diverged,
        finding=findings.adding_finding(heldout_r2, diverged),
    )
