"""The recurrent motion models: building, fitting and scoring them by the protocol."""

import time
import warnings
from collections import Counter

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import Pipeline

from ..ensemble import SeedEnsembleRegressor, member_variants
from ..forecasting import PipelineForecaster, metrics
from ..preprocessing import MocapNormalizer
from .fitting import networks_of
from .motion_results import Evaluation, ModelResult, seed_summary
from .motion_settings import RECURRENT


def ensemble_size(model, settings):
    # The tanh RNN, the paper's contrast, stays one network of the same recipe.
    return settings.ensemble_size if model == "gru" else 1


def _member_params(model, settings):
    """The ensemble's member_params (None: identical members)."""
    if model != "gru" or not settings.member_params or ensemble_size(model, settings) < 2:
        return None
    return [dict(p) for p in settings.member_params]


def member_kind(changes):
    """How a kind of network differs from ``recurrent_params``, for the report."""
    if not changes:
        return "the recipe's parameters"
    return ", ".join(f"{k}={v!r}" for k, v in changes.items())


def network_kinds(settings):
    """The kind of each network of the GRU recipe, in the order of its members."""
    variants = member_variants(_member_params("gru", settings), ensemble_size("gru", settings))
    return [member_kind(v) for v in variants]


def label(model, settings):
    """A recurrent model's name with its size, e.g. "GRU, 120 units, mean of 3 networks"."""
    name = f"{RECURRENT[model][0]}, {settings.recurrent_params['hidden_size']} units"
    size = ensemble_size(model, settings)
    if size < 2:
        return name
    if _member_params(model, settings) is None:
        return f"{name}, mean of {size} networks"
    kinds = ", ".join(f"{n} with {kind}" for kind, n in Counter(network_kinds(settings)).items())
    return f"{name}, mean of {size} networks ({kinds})"


def make_pipeline(model, settings, random_state=None):
    """An unfitted ``Pipeline([MocapNormalizer(), regressor])``; model is a RECURRENT key.

    ``random_state`` None is the settings' own.
    """
    _, cls = RECURRENT[model]
    params = dict(settings.recurrent_params)
    seed = settings.random_state if random_state is None else random_state
    size = ensemble_size(model, settings)
    regressor = cls(random_state=seed, **params)
    if size > 1:
        regressor = SeedEnsembleRegressor(
            cls(**params),
            n_estimators=size,
            member_params=_member_params(model, settings),
            random_state=seed,
        )
    return Pipeline([("normalizer", MocapNormalizer()), ("regressor", regressor)])


def fit_recurrent(model, data, settings, *, verbose=False, random_state=None, pipeline=None):
    """Fit one recurrent pipeline on the raw training part; returns (forecaster, info).

    ``pipeline`` None is :func:`make_pipeline`'s.
    """
    if pipeline is None:
        pipeline = make_pipeline(model, settings, random_state)
    member = "regressor__estimator" if ensemble_size(model, settings) > 1 else "regressor"
    pipeline.set_params(**{f"{member}__verbose": verbose})
    start = time.perf_counter()
    with warnings.catch_warnings():
        # The number of epochs is a chosen hyper-parameter, so reaching it is expected.
        warnings.simplefilter("ignore", ConvergenceWarning)
        pipeline.fit(data.raw_train)
    networks = networks_of(pipeline[-1])
    # The template's parameters: an ensemble's members may each change some.
    template = getattr(pipeline[-1], "estimator", None) or networks[0]
    info = {
        "label": label(model, settings),
        "params": {
            k: v for k, v in template.get_params().items() if k in settings.recurrent_params
        },
        "fit_time_s": time.perf_counter() - start,
        # Over the networks of an ensemble, their mean.
        "n_iter": int(round(np.mean([n.n_iter_ for n in networks]))),
        "final_loss": float(np.mean([n.loss_curve_[-1] for n in networks])),
    }
    return PipelineForecaster(pipeline, data.protocol), info


def evaluate(forecaster, data, settings, generation_noise=0.0):
    """Every metric of the protocol for one model, on the test part.

    The rollouts feed back the predicted means; the long generation draws
    its frames with ``generation_noise`` (a recurrent model's noise_scale)
    when it is above 0.

    Returns
    -------
    evaluation : Evaluation
    """
    curve = metrics.rollout_mse(
        forecaster.rollout, data.test, context=settings.seed_length, horizon=settings.horizon
    )
    seed = data.test[None, : settings.seed_length]
    if generation_noise:
        generated = forecaster.rollout(
            seed,
            settings.n_generate,
            noise_scale=generation_noise,
            random_state=settings.random_state,
        )[0]
    else:
        generated = forecaster.rollout(seed, settings.n_generate)[0]
    long = metrics.long_generation_stats(
        generated, data.real_std, data.gait_feature, window=settings.long_window
    )
    by_feature = metrics.teacher_forced_feature_mse(
        forecaster.next_step, data.test, context=settings.seed_length
    )
    return Evaluation(
        next_step_mse=float(np.mean(by_feature)),
        next_step_by_feature=[float(v) for v in by_feature],
        rollout_mse={
            **{f"h{h}": float(curve[h - 1]) for h in metrics.HORIZONS if h <= settings.horizon},
            "mean_1_25": float(curve.mean()),
        },
        rollout_curve=[float(v) for v in curve],
        long=long,
        generated=generated,
    )


def fit_and_evaluate(model, data, settings, random_state, verbose=False):
    """Fit one recurrent pipeline and score it.

    Returns the ModelResult, the long generation, figure 6's generation and
    the fitted pipeline.
    """
    forecaster, info = fit_recurrent(
        model, data, settings, verbose=verbose, random_state=random_state
    )
    info["label"] = f"{info['label']}, seed {random_state}"
    return (*_score_recurrent(forecaster, info, data, settings), forecaster.pipeline)


def _score_recurrent(forecaster, info, data, settings):
    """A fitted recurrent model's ModelResult, long generation and figure 6's generation."""
    evaluation = evaluate(forecaster, data, settings, settings.generation_noise)
    # Figure 6 seeds with training frames, so its real continuation is long.
    seed = data.train[-1][None, : settings.seed_length]
    train_generated = forecaster.rollout(
        seed,
        settings.n_generate,
        noise_scale=settings.generation_noise,
        random_state=settings.random_state,
    )[0]
    return ModelResult.from_evaluation(evaluation, **info), evaluation.generated, train_generated


def fit_recipe(data, settings, *, n_jobs=1, verbose=False):
    """Fit the GRU recipe (its networks in ``n_jobs`` processes) and score it.

    Returns the recipe's ModelResult, its long generation, figure 6's
    generation, the fitted pipeline, and one ModelResult per network of the
    recipe scored on its own (the recipe itself when it is one network).
    """
    pipeline = make_pipeline("gru", settings)
    if ensemble_size("gru", settings) > 1:
        pipeline.set_params(regressor__n_jobs=n_jobs)
    forecaster, info = fit_recurrent("gru", data, settings, verbose=verbose, pipeline=pipeline)
    result, generated, train_generated = _score_recurrent(forecaster, info, data, settings)
    networks = []
    for network, kind in zip(networks_of(pipeline[-1]), network_kinds(settings)):
        alone = PipelineForecaster(
            Pipeline([("normalizer", pipeline[0]), ("regressor", network)]), data.protocol
        )
        evaluation = evaluate(alone, data, settings, settings.generation_noise)
        networks.append(
            ModelResult.from_evaluation(
                evaluation,
                label=f"{RECURRENT['gru'][0]}, one network, seed {network.random_state}, {kind}",
                fit_time_s=info["fit_time_s"],
                n_iter=int(network.n_iter_),
                final_loss=float(network.loss_curve_[-1]),
            )
        )
    return result, generated, train_generated, pipeline, networks


def seeds_by_kind(networks, settings):
    """:func:`seed_summary` of each kind of the recipe's networks with more than one."""
    kinds = network_kinds(settings)
    out = {}
    for kind in dict.fromkeys(kinds):
        alike = [n for n, k in zip(networks, kinds) if k == kind]
        if len(alike) > 1:
            out[kind] = seed_summary(alike)
    return out or None
