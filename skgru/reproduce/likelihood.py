"""The next frame as a distribution: log-likelihoods on the motion protocol.

A GRU trained with ``loss="gaussian"`` (the motion recipe, with the changes
of the motion settings' ``likelihood_params``) predicts
a mean and a standard deviation for each of the 49 features of the next
frame. Scored on the protocol's test part (targets from frame 50 on, each
prediction seeing every real frame before it), in the protocol's z-units,
against a ridge AR whose Gaussian has a per-feature standard deviation from
its training residuals: the log-likelihood per frame (nats, summed over the
49 features) and the share of values inside the 95% intervals. The long
generation is drawn from the Gaussian (``noise_scale`` 1, and the motion
settings' ``generation_noise`` for a narrower draw) beside the deterministic
mean rollout. For a :class:`~skgru.SeedEnsembleRegressor` the density is the
equal mixture of its networks' Gaussians.
"""

import functools
from dataclasses import dataclass, field

import numpy as np

from ..ensemble import mixture_log_density, mixture_std
from ..forecasting import PipelineForecaster, RidgeAR, ZeroVelocity, metrics
from . import generation_measures
from .fitting import networks_of
from .results import NOT_IN_REPORT, OMIT_IF_NONE

#: The two-sided 95% point of the standard normal.
Z95 = 1.959964


@dataclass
class GaussianScore:
    """One model's Gaussian next-frame predictions on the test part."""

    label: str
    log_likelihood_per_frame: float
    coverage_95: float
    mse: float


@dataclass
class LikelihoodResult:
    """The likelihood experiment, as the report reads it."""

    models: dict
    long: dict
    fit_time_s: float
    params: dict
    per_frame: dict = field(repr=False, metadata=NOT_IN_REPORT)
    #: The parameters in which the Gaussian GRU differs from the recipe.
    recipe_changes: dict = field(default_factory=dict)
    #: Generation label -> its measures (:mod:`.generation_measures`).
    generation: dict = field(default=None, metadata=OMIT_IF_NONE)


def score_gaussian(label, truth, means, stds):
    """Scores of an equal mixture of Gaussians, one per row of ``means`` and ``stds``.

    ``means`` and ``stds`` are (n_members, n_frames, d); one member is one
    Gaussian. The interval is the mixture's mean plus or minus Z95 times its
    standard deviation.
    """
    per_frame = mixture_log_density(truth, means, stds)
    mean = means.mean(axis=0)
    std = mixture_std(means, stds, mean)
    return GaussianScore(
        label=label,
        log_likelihood_per_frame=float(per_frame.mean()),
        coverage_95=float(np.mean(np.abs(truth - mean) <= Z95 * std)),
        mse=float(np.mean((truth - mean) ** 2)),
    ), per_frame


def pipeline_gaussian(pipeline, data, context):
    """Means and stds of the next frames of the test part, in protocol units.

    One row per network: (n_networks, n_frames, d), a single network or the
    members of a :class:`~skgru.SeedEnsembleRegressor`.
    """
    normalizer, regressor = pipeline[0], pipeline[-1]
    model_frames = normalizer.transform(data.protocol.inverse_transform(data.test))
    means, stds = [], []
    for network in networks_of(regressor):
        mean, std = network.predict(model_frames[None], return_std=True)
        mean = data.protocol.transform(normalizer.inverse_transform(mean))[0]
        # Both normalisers are affine per feature: a std scales by the ratio of scales.
        std = std[0] * normalizer.scale_ / data.protocol.scale_
        means.append(mean[context - 1 : -1])
        stds.append(std[context - 1 : -1])
    return np.stack(means), np.stack(stds)


def _ridge_residual_std(ridge, data):
    # Residuals of the steps with a full history behind them.
    k = ridge.order
    residuals = np.concatenate([ridge.next_step(s)[k - 1 : -1] - s[k:] for s in data.train])
    return residuals.std(axis=0)


def _ridge_gaussian(ridge, std, data, context):
    mean = ridge.next_step(data.test)[context - 1 : -1]
    return mean[None], np.broadcast_to(std, mean.shape)[None]


#: The label of draws at noise_scale=1 whose deviations carry over from frame
#: to frame (``noise_correlation="fitted"``).
CORRELATED = "sampled, noise_scale=1, correlated draws"


#: What the Gaussian GRU's entries of ``LikelihoodResult.generation`` start with.
GRU_GENERATION = "GRU, Gaussian output, "


def _sampled(noise_scale):
    """The label of independent draws at ``noise_scale``."""
    return f"sampled, noise_scale={noise_scale:g}"


def _generations(settings):
    """Each generation's label, noise_scale and further ``sample`` parameters.

    The mean rollout, the draws at each noise scale, then correlated draws.
    """
    noises = sorted({0.0, float(settings.generation_noise), 1.0})
    ways = [(_sampled(n) if n else "deterministic", n, {}) for n in noises]
    return ways + [(CORRELATED, 1.0, {"noise_correlation": "fitted"})]


def gru_draws(result, noise_scale):
    """The Gaussian GRU's next-frame score and its independent draws at ``noise_scale``.

    Returns its :class:`GaussianScore`, the statistics of its long
    generation and its generation measures, from a :class:`LikelihoodResult`
    that drew at that scale.
    """
    name = _sampled(noise_scale)
    return (
        result.models["gru_gaussian"],
        result.long[name],
        result.generation[GRU_GENERATION + name],
    )


def _long_generations(pipeline, data, settings):
    normalizer, regressor = pipeline[0], pipeline[-1]
    seed = normalizer.transform(
        data.protocol.inverse_transform(data.test[None, : settings.seed_length])
    )
    out = {}
    for name, noise, params in _generations(settings):
        frames = regressor.sample(
            seed,
            settings.n_generate,
            noise_scale=noise,
            random_state=settings.random_state,
            **params,
        )
        frames = data.protocol.transform(normalizer.inverse_transform(frames))[0]
        out[name] = metrics.long_generation_stats(
            frames, data.real_std, data.gait_feature, window=settings.long_window
        )
    return out


def _generation_measures(pipeline, ridge, ridge_std, data, settings):
    """NPSS, diversity and coverage of the Gaussian GRU's generations and the baselines'."""
    context, seed = settings.seed_length, settings.random_state
    forecaster = PipelineForecaster(pipeline, data.protocol)
    out = {}
    for name, noise, params in _generations(settings):
        out[GRU_GENERATION + name] = generation_measures.measures(
            functools.partial(forecaster.rollout, **params),
            data.test,
            context,
            noise,
            seed,
            settings.coverage_stride,
        )

    def ridge_sampler(seeds, n_steps, noise_scale, random_state):
        return ridge.rollout(seeds, n_steps, noise_scale * ridge_std, random_state)

    out[f"{ridge.name}, deterministic"] = {
        "npss": generation_measures.deterministic_npss(ridge.rollout, data.test, context)
    }
    out[f"{ridge.name}, Gaussian residuals, sampled, noise_scale=1"] = generation_measures.measures(
        ridge_sampler, data.test, context, 1.0, seed, settings.coverage_stride
    )
    out["zero velocity"] = {
        "npss": generation_measures.deterministic_npss(ZeroVelocity().rollout, data.test, context)
    }
    return out


def run(data, settings, ridge_params, pipeline, fit_time_s):
    """The likelihood experiment on the protocol's split.

    Parameters
    ----------
    data : ProtocolData
    settings : MotionSettings
        Its recipe (``recurrent_params``) and the Gaussian GRU's changes to it
        (``likelihood_params``), the recipe's number of networks, seed
        length, generation length and ``random_state``.
    ridge_params : dict
        ``order`` and ``alpha`` of the ridge AR chosen on the validation tail.
    pipeline : Pipeline
        The Gaussian GRU of :func:`gaussian_params`, fitted on the raw
        training part (the recipe itself where ``likelihood_params`` changes
        nothing); ``fit_time_s`` its fit's seconds.
    """
    context = settings.seed_length
    truth = data.test[context:]
    ridge = RidgeAR(ridge_params["order"], ridge_params["alpha"]).fit(data.train)
    ridge_std = _ridge_residual_std(ridge, data)
    scores, per_frame = {}, {}
    size = len(networks_of(pipeline[-1]))
    gru_label = "GRU, Gaussian output" + (f", mixture of {size} networks" if size > 1 else "")
    for key, label, (mean, std) in (
        ("gru_gaussian", gru_label, pipeline_gaussian(pipeline, data, context)),
        (
            "ridge_ar_gaussian",
            f"{ridge.name}, Gaussian residuals",
            _ridge_gaussian(ridge, ridge_std, data, context),
        ),
    ):
        scores[key], per_frame[key] = score_gaussian(label, truth, mean, std)
    return LikelihoodResult(
        models=scores,
        long=_long_generations(pipeline, data, settings),
        fit_time_s=fit_time_s,
        params=gaussian_params(settings),
        per_frame=per_frame,
        recipe_changes=dict(settings.likelihood_params),
        generation=_generation_measures(pipeline, ridge, ridge_std, data, settings),
    )


def gaussian_params(settings):
    """The likelihood experiment's Gaussian GRU: the recipe with ``likelihood_params``."""
    return dict(settings.recurrent_params, **settings.likelihood_params, loss="gaussian")
