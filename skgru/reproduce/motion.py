"""Next-frame prediction and generation on the MIT walking data, by the protocol.

The protocol is :mod:`skgru.forecasting.mit_protocol`'s. Models see raw
channels: each is a ``Pipeline([MocapNormalizer(), regressor])`` whose
normaliser learns its statistics from the training frames alone, and its
outputs are mapped back to the protocol's units to be scored. The
baselines' parameters are chosen on the validation tail of the training
part, never on the test part. :func:`run` is the whole experiment; its parts
are :mod:`.motion_settings`, :mod:`.motion_models` and :mod:`.motion_results`.
"""

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

from ..forecasting import RidgeAR, ZeroVelocity, protocol_data, select_ridge_ar
from . import forecasting_recipe, likelihood
from .fitting import run_tasks
from .motion_models import (
    ensemble_size,
    evaluate,
    fit_and_evaluate,
    fit_recipe,
    fit_recurrent,
    seeds_by_kind,
)
from .motion_results import ModelResult, MotionArrays, MotionResult, data_summary
from .motion_settings import MotionSettings
from .neighbours import Blend, NearestNeighbourContinuation, RidgeARFrames, select_neighbours


def _baselines(data, settings, models, generated):
    """Score zero velocity, the ridge AR, the nearest neighbours and their blend.

    The ridge AR's order and penalty, and the neighbours' window and count,
    are chosen on the validation tail. Returns those choices.
    """
    (order, alpha), candidates = select_ridge_ar(
        data.fit_part(), data.validation(), orders=settings.ar_orders, alphas=settings.ar_alphas
    )
    (window, count), neighbour_scores = select_neighbours(
        data.fit_part(),
        data.validation(),
        windows=settings.neighbour_windows,
        n_neighbors=settings.neighbour_counts,
    )
    ridge = RidgeAR(order, alpha).fit(data.train)
    neighbours = NearestNeighbourContinuation(window, count).fit(data.train)
    blend = Blend(
        [neighbours, RidgeARFrames(ridge)],
        f"mean of the nearest neighbours and the ridge AR({order})",
    )
    baselines = {
        "zero_velocity": (ZeroVelocity().fit(data.train), None),
        "ridge_ar": (ridge, {"order": order, "alpha": alpha}),
        "nearest_neighbours": (neighbours, {"window": window, "n_neighbors": count}),
        "blend": (blend, None),
    }
    for key, (model, params) in baselines.items():
        start = time.perf_counter()
        evaluation = evaluate(model, data, settings)
        generated[key] = evaluation.generated
        models[key] = ModelResult.from_evaluation(
            evaluation, label=model.name, fit_time_s=time.perf_counter() - start, params=params
        )
    return {
        "ridge_ar": {"order": order, "alpha": alpha, "candidates": candidates},
        "nearest_neighbours": {
            "window": window,
            "n_neighbors": count,
            "candidates": neighbour_scores,
        },
    }


def _run_likelihood(data, settings, ridge):
    # The Gaussian GRU: the recipe with likelihood_params, as many networks.
    gaussian = replace(settings, recurrent_params=likelihood.gaussian_params(settings))
    forecaster, info = fit_recurrent("gru", data, gaussian)
    return likelihood.run(data, settings, ridge, forecaster.pipeline, info["fit_time_s"])


def _reuses_the_recipe(settings):
    """Whether the likelihood experiment can score the GRU recipe itself."""
    return (
        settings.recurrent_params.get("loss") == "gaussian"
        and "gru" in settings.models
        and not settings.likelihood_params
    )


def _recurrent_tasks(data, settings, ridge, verbose):
    """The fits other than the GRU recipe, as keyword arguments for :func:`run_tasks`."""
    tasks = [
        dict(
            function=fit_and_evaluate,
            model=key,
            data=data,
            settings=settings,
            random_state=settings.random_state,
            verbose=verbose,
        )
        for key in settings.models
        if key != "gru"
    ]
    if not _reuses_the_recipe(settings):
        tasks.append(dict(function=_run_likelihood, data=data, settings=settings, ridge=ridge))
    return tasks


def _call(function, **kwargs):
    return function(**kwargs)


def run(walking, settings, *, stage=None, verbose=False, n_jobs=1):
    """The whole motion experiment.

    Parameters
    ----------
    walking : Bunch
        From :func:`~skgru.datasets.load_mit_walking`.
    settings : MotionSettings
    stage : callable, default=None
        Called with a short description as each step starts (progress).
    verbose : bool, default=False
        Show the recurrent models' epoch progress bars (with ``n_jobs=1``).
    n_jobs : int, default=1
        Processes for the recurrent fits (the GRU recipe's networks, then the
        tanh RNN and, unless the recipe itself is scored, the Gaussian GRU),
        each with one torch thread.

    Returns
    -------
    result : MotionResult
        The split, the baselines' choices, every model's metrics (the GRU
        recipe, the mean of its networks, as ``models["gru"]``; its networks
        each on their own summarised in ``seeds``),
        the log-likelihoods, the recipe for forecasting scored on the
        recipe's fits and, for the figures, the generations and the data.
    """
    say = stage or (lambda text: None)
    data = protocol_data(walking)
    models, generated = {}, {}

    say("baselines: ridge AR(k) and nearest neighbours chosen on the validation tail")
    validation = _baselines(data, settings, models, generated)

    likelihood_result, forecasting, networks, train_generated = None, None, [], None
    tasks = _recurrent_tasks(data, settings, validation["ridge_ar"], verbose and n_jobs == 1)
    with ThreadPoolExecutor(max_workers=1) as background:
        # With several processes, the other fits run here beside the recipe's
        # networks: 3 networks in 2 processes leave a core free for the last
        # network's whole fit.
        others = background.submit(run_tasks, _call, tasks, 1) if n_jobs > 1 else None
        if "gru" in settings.models:
            size = ensemble_size("gru", settings)
            say(
                f"training the GRU recipe ({size} network(s) in {min(n_jobs, size)} "
                f"process(es)) and {len(tasks)} other recurrent fit(s)"
            )
            models["gru"], generated["gru"], train_generated, pipeline, networks = fit_recipe(
                data, settings, n_jobs=n_jobs, verbose=verbose and n_jobs == 1
            )
            if _reuses_the_recipe(settings):
                likelihood_result = likelihood.run(
                    data,
                    settings,
                    validation["ridge_ar"],
                    pipeline=pipeline,
                    fit_time_s=models["gru"].fit_time_s,
                )
            if settings.forecasting_changes:
                say("the recipe for forecasting: the same networks with their errors carried over")
                forecasting = forecasting_recipe.run(
                    data, settings, pipeline, models["gru"], likelihood=likelihood_result
                )
        outputs = others.result() if others is not None else run_tasks(_call, tasks, 1)
    if not _reuses_the_recipe(settings):
        likelihood_result = outputs.pop()
    for task, (result, generation, _, _) in zip(tasks, outputs):
        models[task["model"]], generated[task["model"]] = result, generation

    arrays = MotionArrays(
        generated=generated,
        train_generated=train_generated,
        train_real=data.train[-1],
        test_real=data.test,
        protocol=data.protocol,
        skeleton=data.skeleton,
        frame_rate=data.frame_rate,
    )
    return MotionResult(
        data=data_summary(data),
        validation=validation,
        models=models,
        arrays=arrays,
        seeds=seeds_by_kind(networks, settings),
        likelihood=likelihood_result,
        forecasting=forecasting,
    )


__all__ = ["MotionSettings", "run"]
