"""The recurrent cells the synthetic tasks compare, and running their fits in parallel."""

import warnings

from sklearn.exceptions import ConvergenceWarning
from sklearn.utils.parallel import Parallel, delayed

from ..regressors import GRUSequenceRegressor, TanhSequenceRegressor

#: The recurrent models compared, by their stable key: (label, class, parameters).
MODELS = {
    "gru_reset_after": (
        "GRU, reset after (torch's nn.GRU)",
        GRUSequenceRegressor,
        {"reset_after": True},
    ),
    "gru_reset_before": (
        "GRU, reset before (the paper's)",
        GRUSequenceRegressor,
        {"reset_after": False},
    ),
    "tanh": ("tanh RNN", TanhSequenceRegressor, {}),
}


#: How every experiment's fits run: on the CPU, one torch thread each, quietly,
#: from scratch, in float32.
RUN_PARAMS = {
    "dtype": "float32",
    "device": "cpu",
    "n_threads": 1,
    "verbose": False,
    "warm_start": False,
}


def make_model(model, params, random_state):
    """An unfitted regressor: ``model`` is a key of MODELS, ``params`` its parameters."""
    _, cls, cell_params = MODELS[model]
    return cls(random_state=random_state, **cell_params, **params)


def fit_quietly(estimator, X, y):
    """Fit, without the warning that the epochs ran out.

    The experiments train for a set number of epochs: stopping at
    ``max_iter`` is their protocol, not a problem to warn about.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return estimator.fit(X, y)


def networks_of(regressor):
    """The fitted networks of a regressor: a SeedEnsembleRegressor's members, or itself."""
    return getattr(regressor, "estimators_", [regressor])


def run_tasks(function, tasks, n_jobs, progress=None):
    """``[function(**task) for task in tasks]``, in ``n_jobs`` processes.

    Parameters
    ----------
    function : callable
        A module-level function (the worker processes import it).
    tasks : list of dict
        Keyword arguments of each call.
    n_jobs : int
        Processes; 1 runs the calls here, one after the other.
    progress : tqdm bar or None, default=None
        Advanced by one as each call returns.

    Returns
    -------
    results : list
        In the order of ``tasks``.
    """
    if n_jobs == 1:
        calls = (function(**task) for task in tasks)
    else:
        calls = Parallel(n_jobs=n_jobs, return_as="generator")(
            delayed(function)(**task) for task in tasks
        )
    results = []
    for result in calls:
        results.append(result)
        if progress is not None:
            progress.update(1)
    return results
