"""The recipe for forecasting, scored on the MIT protocol beside the recipe.

:func:`skgru.recipes.motion_params` with ``forecasting=True`` gives the
recipe's networks, fitted the same way, whose forecasts take in each one-step
error they have seen (``error_model="ar1"``). Since its fits are the
recipe's, the recipe fitted for the report is scored a second time with the
motion settings' ``forecasting_changes`` set on its networks: the protocol's
errors, the next frame's Gaussian, and its samples at ``noise_scale=1``
(their long generation and the measures of :mod:`.generation_measures`).
"""

import copy
from dataclasses import dataclass

from ..forecasting import PipelineForecaster, metrics
from . import generation_measures
from .fitting import networks_of
from .likelihood import gru_draws, pipeline_gaussian, score_gaussian
from .motion_models import evaluate
from .motion_results import ModelResult

#: The noise_scale of the samples that are scored: the model's own distribution.
SAMPLE_NOISE = 1.0
#: The parameters that change what a fitted network answers and not its fit,
#: so that setting them on the recipe's fitted networks is the other recipe.
AFTER_FIT_PARAMS = frozenset({"error_model"})


@dataclass
class Distribution:
    """How one model's distribution does on the test part."""

    #: Its next-frame Gaussian (a GaussianScore).
    gaussian: object
    #: The long generation's statistics of frames drawn at ``noise_scale=1``.
    sampled_long: dict
    #: NPSS, diversity and coverage 25 frames ahead of its samples at ``noise_scale=1``.
    sampled: dict


@dataclass
class ForecastingResult:
    """The recipe for forecasting on the test part, beside the recipe, as the report reads it."""

    #: What it changes from the recipe's parameters.
    changes: dict
    #: The protocol's errors of its mean, and its long generation at the
    #: motion settings' ``generation_noise``.
    model: ModelResult
    #: The recipe's distribution and the recipe for forecasting's, scored alike.
    recipe: Distribution
    forecasting: Distribution


def with_changes(pipeline, changes):
    """A copy of a fitted pipeline whose networks have ``changes`` set; the original is untouched.

    An ensemble's template ``estimator`` takes them too, so that its
    parameters say what its networks are. Only :data:`AFTER_FIT_PARAMS` can
    change: any other would need the networks fitted again (ValueError).
    """
    refitted = sorted(set(changes) - AFTER_FIT_PARAMS)
    if refitted:
        raise ValueError(
            f"{', '.join(refitted)} would change how the networks are fitted, so the "
            "recipe's fitted networks cannot be scored with it; only "
            f"{', '.join(sorted(AFTER_FIT_PARAMS))} can change after a fit."
        )
    changed = copy.deepcopy(pipeline)
    regressor = changed[-1]
    for network in networks_of(regressor):
        network.set_params(**changes)
    if getattr(regressor, "estimator", None) is not None:
        regressor.estimator.set_params(**changes)
    return changed


def _distribution(pipeline, label, data, settings):
    context, seed = settings.seed_length, settings.random_state
    gaussian, _ = score_gaussian(
        label, data.test[context:], *pipeline_gaussian(pipeline, data, context)
    )
    forecaster = PipelineForecaster(pipeline, data.protocol)
    drawn = forecaster.rollout(
        data.test[None, :context], settings.n_generate, noise_scale=SAMPLE_NOISE, random_state=seed
    )[0]
    return Distribution(
        gaussian=gaussian,
        sampled_long=metrics.long_generation_stats(
            drawn, data.real_std, data.gait_feature, window=settings.long_window
        ),
        sampled=generation_measures.measures(
            forecaster.rollout, data.test, context, SAMPLE_NOISE, seed, settings.coverage_stride
        ),
    )


def run(data, settings, pipeline, recipe, likelihood=None):
    """Score the fitted recipe with and without ``settings.forecasting_changes`` on the test part.

    Parameters
    ----------
    data : ProtocolData
    settings : MotionSettings
    pipeline : Pipeline
        The fitted recipe (it is copied, not changed).
    recipe : ModelResult
        The recipe's result: the recipe for forecasting's label adds what
        changed to its label, and its fit is the recipe's.
    likelihood : LikelihoodResult, default=None
        The likelihood experiment's result where it scored this recipe
        itself: the recipe's distribution is then read from it rather than
        scored again.

    Returns
    -------
    result : ForecastingResult
    """
    changes = dict(settings.forecasting_changes)
    changed = with_changes(pipeline, changes)
    written = ", ".join(f"{k}={v!r}" for k, v in changes.items())
    evaluation = evaluate(
        PipelineForecaster(changed, data.protocol), data, settings, settings.generation_noise
    )
    model = ModelResult.from_evaluation(
        evaluation,
        label=f"{recipe.label}, {written}",
        fit_time_s=recipe.fit_time_s,
        n_iter=recipe.n_iter,
        final_loss=recipe.final_loss,
        params=None if recipe.params is None else {**recipe.params, **changes},
    )
    return ForecastingResult(
        changes=changes,
        model=model,
        recipe=(
            _distribution(pipeline, recipe.label, data, settings)
            if likelihood is None
            else Distribution(*gru_draws(likelihood, SAMPLE_NOISE))
        ),
        forecasting=_distribution(changed, model.label, data, settings),
    )
