"""Next-frame prediction and generation on the MIT walking data, by the protocol.

The protocol (the project's benchmark protocol): train on sequences 1 and 2
and frames [0, 2502) of sequence 3, test on frames [2502, 3128) of sequence 3;
every error is a per-feature mean squared error in z-units, the 49 varying
channels z-scored over all 3,826 frames (Taylor's convention). Models see raw
channels: each is a ``Pipeline([MocapNormalizer(), regressor])`` whose
normaliser learns its statistics from the training frames alone, and its
outputs are mapped back to the protocol's units to be scored. Hyper-parameters
are chosen on a validation tail of the training part, frames [2002, 2502) of
sequence 3, never on the test part.
"""

import time
import warnings
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import Pipeline

from ..ensemble import SeedEnsembleRegressor, member_variants
from ..preprocessing import MocapNormalizer
from ..regressors import GRUSequenceRegressor, TanhSequenceRegressor
from . import metrics
from . import likelihood
from .baselines import RidgeAR, ZeroVelocity, select_ridge_ar
from .fitting import networks_of, run_tasks
from .neighbours import Blend, NearestNeighbourContinuation, RidgeARFrames, select_neighbours
from .results import NOT_IN_REPORT, OMIT_IF_NONE, SeedSummary

#: Frames of sequence 3 that belong to the training part.
TRAIN_END = 2502
#: The validation tail cut from the training part, for model selection.
VALIDATION_FRAMES = 500
#: The feature whose rhythm gives the gait period: the left knee's flexion.
GAIT_CHANNEL = "lknee_ry"

#: The recurrent models, by stable key: (name, class).
RECURRENT = {
    "gru": ("GRU", GRUSequenceRegressor),
    "tanh": ("tanh RNN", TanhSequenceRegressor),
}

# Chosen on the validation tail (frames [2002, 2502) of sequence 3), by the
# next-step error and the mean rollout error over h = 1..25 (two seeds each),
# with the long generation's amplitude as a check, among four candidates that
# all predict the change from the last frame and stop early on the end of
# each training sequence: with noise 0.1 on the inputs, 25 steps of every
# minibatch generated from the model's own outputs, weight decay 1e-3 and a
# cosine schedule from 0.002, windows of 100 steps starting every 50 (half a
# window), the validation next-step error was 0.038 (against
# 0.040 to 0.042 for the others) at a mean rollout error of 0.34 to 0.37
# (0.34 to 0.43). Trained as a Gaussian (loss="gaussian", the means scored),
# the same recipe did better still on the validation tail (next-step 0.036 and
# 0.038 against 0.039 and 0.038, mean rollout 0.30 and 0.36 against 0.33 and
# 0.33), so the recipe is a Gaussian GRU. Feeding the networks each frame's
# change beside the frame (input_differences=True) then lowered the next-step
# error of three networks from 0.037-0.040 to 0.035-0.039 (the mean of the
# three: 0.0376 to 0.0346) and the mean rollout error of their mean from 0.34
# to 0.32. Every parameter is set, so that the recipe does not move with the
# estimators' defaults.
_RECURRENT_PARAMS = {
    "hidden_size": 120,
    "num_layers": 1,
    "residual": True,
    "input_noise": 0.1,
    "rollout_steps": 25,
    "alpha": 1e-3,
    "solver": "adam",
    "learning_rate_init": 0.002,
    "learning_rate": "cosine",
    "batch_size": 8,
    "window_length": 100,
    "window_stride": "auto",
    "max_iter": 200,
    "tol": 1e-4,
    "n_iter_no_change": 20,
    "early_stopping": True,
    "validation_fraction": 0.1,
    "max_grad_norm": 1.0,
    "loss": "gaussian",
    "input_differences": True,
    "rollout_weight": 1.0,
    # The recipe was chosen without a moving average of the weights; its
    # mean of 6 networks already averages out their noise.
    "ema_momentum": 0.0,
}

# The likelihood experiment scores the GRU recipe itself. Noise on the inputs
# while training widens the predicted standard deviations (the network learns
# the error it makes from noisy frames, and is then given clean ones), which
# costs likelihood: when every network of the recipe had rollouts and input
# noise 0.1, a mixture of 3 of them scored 24.0 nats per frame on the
# validation tail, and 26.41 with input noise 0.05, so the experiment fitted
# networks of its own. The recipe's teacher-forced networks have the lower
# noise, and its mixture of 6 (random_state 0) scores 28.68 there (95%
# coverage 0.971; the ridge AR's Gaussian 12.43).
_LIKELIHOOD_PARAMS = {}

# What the GRU recipe's members change from _RECURRENT_PARAMS, in turn (see
# SeedEnsembleRegressor's member_params). Rollouts make a network steady when
# it generates, and cost it accuracy one step ahead; on the validation tail,
# 3 networks trained with teacher forcing alone (rollout_steps=0, with less
# input noise, 0.05) had a mean with a next-step error of 0.0312, 0.0310 and
# 0.0307 (seeds 0, 1, 2) against 0.0346 for 3 of the rollout networks, but
# an error 25 frames ahead of 0.52, 0.49, 0.49 against 0.44, and a gait of
# 36 to 38 frames where the real one is 33. The mean of 3 of each had 0.0318
# and 0.0314 at next step, 0.45 and 0.44 at 25 frames (seeds 0, 1), with a
# mean rollout error (0.31, 0.30) below either kind's, and no blow-up.
_MEMBER_PARAMS = ({"rollout_steps": 0, "input_noise": 0.05}, {})


@dataclass(frozen=True)
class MotionSettings:
    """What the motion experiment trains and generates.

    The defaults are the full run; :meth:`quick` is a small version that
    exercises every stage.
    """

    recurrent_params: dict = field(default_factory=lambda: dict(_RECURRENT_PARAMS))
    models: tuple = tuple(RECURRENT)
    random_state: int = 0
    #: The GRU recipe is the mean of this many networks fitted with different
    #: seeds (a SeedEnsembleRegressor; 1 is a single network), its networks
    #: fitted in parallel; each network is also scored on its own, and their
    #: mean and spread (each kind of ``member_params`` apart) are the report's
    #: figures over seeds. On the validation tail, the mean of 3 networks
    #: with rollouts had a next-step error of 0.0346 where the networks had
    #: 0.0353 to 0.0388, and the mean of 6 (3 of each kind) 0.0313 where they
    #: had 0.0319 to 0.0358.
    ensemble_size: int = 6
    #: What the networks of the recipe change from ``recurrent_params``, in
    #: turn (SeedEnsembleRegressor's ``member_params``): with 6 networks and
    #: the two entries of _MEMBER_PARAMS, 3 are trained with teacher forcing
    #: alone and 3 with rollouts. Empty: every network is ``recurrent_params``.
    member_params: tuple = _MEMBER_PARAMS
    #: The long generation of the recurrent models draws each frame from the
    #: predicted Gaussian with this noise_scale (0 feeds back the means): the
    #: largest of 0.25, 0.3, 0.35, 0.5 and 0.75 with no blow-up in any draw
    #: of the recipe on the validation tail (4 draws of the recipe of
    #: random_state 0 at 0.25 to 0.5, and of random_state 1 at 0.35 to 0.75).
    #: The recipe's mean rollout shrinks towards the average pose; at 0.25
    #: the median std ratio of the draws was 0.57 to 0.71, at 0.5 0.81 to
    #: 0.96 (gait 32.1 to 35.4 frames, the real one 32.9), and at 0.75 2 of
    #: 4 draws blew up. A network
    #: alone is less steady than the mean of 6 (when the recipe was 3
    #: networks with rollouts, two single networks blew up in 12 of 20 draws
    #: at 0.5); the rollout errors always score the means.
    generation_noise: float = 0.5
    #: What the likelihood experiment's Gaussian GRU changes from the recipe
    #: (``recurrent_params``), as many networks as the recipe; empty scores the
    #: recipe itself. Chosen on the validation tail by the mixture's
    #: log-likelihood per frame: see _LIKELIHOOD_PARAMS.
    likelihood_params: dict = field(default_factory=lambda: dict(_LIKELIHOOD_PARAMS))
    neighbour_windows: tuple = (5, 10, 20)
    neighbour_counts: tuple = (1, 5, 20, 50)
    seed_length: int = metrics.CONTEXT
    horizon: int = 25
    n_generate: int = 1000
    long_window: tuple = metrics.LONG_WINDOW
    ar_orders: tuple = (1, 2, 3, 5, 10)
    ar_alphas: tuple = (0.01, 0.1, 1.0, 10.0)
    filmstrip_frames: tuple = tuple(range(900, 948, 4))
    gif_step: int = 4

    @classmethod
    def quick(cls):
        params = dict(_RECURRENT_PARAMS, hidden_size=16, max_iter=2)
        return cls(recurrent_params=params, n_generate=150, long_window=(50, 150),
                   ar_orders=(1, 3), ar_alphas=(1.0,), filmstrip_frames=(100, 110, 120),
                   gif_step=10, neighbour_windows=(5,),
                   neighbour_counts=(20,), ensemble_size=4)


@dataclass
class ProtocolData:
    """The protocol's split of the MIT walking data."""

    raw_train: list        # the training part, raw channels (list of (T_i, 108))
    raw_test: np.ndarray   # the test part, raw channels (626, 108)
    protocol: MocapNormalizer  # the all-frames z-scoring that defines the units
    train: list            # the training part in protocol units
    test: np.ndarray       # the test part in protocol units
    real_std: np.ndarray   # each feature's std over all real frames
    gait_feature: int      # column of the gait feature among the 49
    feature_names: list    # the 49 features' channel names
    skeleton: object
    frame_rate: float

    def fit_part(self):
        """The training part without the validation tail (protocol units)."""
        *first, last = self.train
        return [*first, last[: -VALIDATION_FRAMES]]

    def validation(self):
        return self.train[-1][-VALIDATION_FRAMES:]

    def validation_split(self):
        """The same split one level down: the fit part to train, the validation tail to test.

        What the recipe was chosen on; the units stay the protocol's.
        """
        *first, last = self.raw_train
        return replace(self, raw_train=[*first, last[:-VALIDATION_FRAMES]],
                       raw_test=last[-VALIDATION_FRAMES:], train=self.fit_part(),
                       test=self.validation())


def protocol_data(walking):
    """Split the output of :func:`~skgru.datasets.load_mit_walking` by the protocol."""
    sequences = walking.data
    if len(sequences) != 3 or sequences[2].shape[0] <= TRAIN_END:
        raise ValueError("The MIT walking data must have 3 sequences, the last longer "
                         f"than {TRAIN_END} frames.")
    raw_train = [sequences[0], sequences[1], sequences[2][:TRAIN_END]]
    raw_test = sequences[2][TRAIN_END:]
    protocol = MocapNormalizer().fit(sequences)
    names = [walking.channel_names[c] for c in protocol.feature_columns_]
    return ProtocolData(
        raw_train=raw_train,
        raw_test=raw_test,
        protocol=protocol,
        train=protocol.transform(raw_train),
        test=protocol.transform(raw_test),
        real_std=np.concatenate(protocol.transform(sequences)).std(axis=0),
        gait_feature=names.index(GAIT_CHANNEL),
        feature_names=names,
        skeleton=walking.skeleton,
        frame_rate=float(walking.frame_rate),
    )


class PipelineForecaster:
    """A fitted ``Pipeline([MocapNormalizer(), regressor])`` seen in protocol units.

    Frames in protocol units go back to raw channels, through the pipeline's
    own normaliser into the regressor, and its outputs come back the same way.
    """

    def __init__(self, pipeline, protocol):
        self.pipeline = pipeline
        self.protocol = protocol

    def _to_model(self, z):
        return self.pipeline[0].transform(self.protocol.inverse_transform(z))

    def _from_model(self, z):
        return self.protocol.transform(self.pipeline[0].inverse_transform(z))

    def next_step(self, frames):
        raw = self.protocol.inverse_transform(np.asarray(frames)[None])
        return self._from_model(self.pipeline.predict(raw))[0]

    def rollout(self, seeds, n_steps, noise_scale=0.0, random_state=None):
        frames = self.pipeline[-1].sample(self._to_model(seeds), n_steps,
                                          noise_scale=noise_scale, random_state=random_state)
        return self._from_model(frames)


def _ensemble_size(model, settings):
    # The tanh RNN, the paper's contrast, stays one network of the same recipe.
    return settings.ensemble_size if model == "gru" else 1


def _member_params(model, settings):
    """The ensemble's member_params (None: identical members)."""
    if model != "gru" or not settings.member_params or _ensemble_size(model, settings) < 2:
        return None
    return [dict(p) for p in settings.member_params]


def member_kind(changes):
    """How a kind of network differs from ``recurrent_params``, for the report."""
    if not changes:
        return "the recipe's parameters"
    return ", ".join(f"{k}={v!r}" for k, v in changes.items())


def network_kinds(settings):
    """The kind of each network of the GRU recipe, in the order of its members."""
    variants = member_variants(_member_params("gru", settings), _ensemble_size("gru", settings))
    return [member_kind(v) for v in variants]


def label(model, settings):
    """A recurrent model's name with its size, e.g. "GRU, 120 units, mean of 3 networks"."""
    name = f"{RECURRENT[model][0]}, {settings.recurrent_params['hidden_size']} units"
    size = _ensemble_size(model, settings)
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
    size = _ensemble_size(model, settings)
    regressor = cls(random_state=seed, **params)
    if size > 1:
        regressor = SeedEnsembleRegressor(cls(**params), n_estimators=size,
                                          member_params=_member_params(model, settings),
                                          random_state=seed)
    return Pipeline([("normalizer", MocapNormalizer()), ("regressor", regressor)])


def fit_recurrent(model, data, settings, *, verbose=False, random_state=None, pipeline=None):
    """Fit one recurrent pipeline on the raw training part; returns (forecaster, info).

    ``pipeline`` None is :func:`make_pipeline`'s.
    """
    if pipeline is None:
        pipeline = make_pipeline(model, settings, random_state)
    member = "regressor__estimator" if _ensemble_size(model, settings) > 1 else "regressor"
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
        "params": {k: v for k, v in template.get_params().items()
                   if k in settings.recurrent_params},
        "fit_time_s": time.perf_counter() - start,
        # Over the networks of an ensemble, their mean.
        "n_iter": int(round(np.mean([n.n_iter_ for n in networks]))),
        "final_loss": float(np.mean([n.loss_curve_[-1] for n in networks])),
    }
    return PipelineForecaster(pipeline, data.protocol), info


@dataclass
class Evaluation:
    """Every metric of the protocol for one model on the test part.

    ``rollout_mse`` has ``h1``, ``h5``, ``h10``, ``h25`` and ``mean_1_25``;
    ``rollout_curve`` is h = 1..25; ``long`` comes from
    :func:`~skgru.reproduce.metrics.long_generation_stats`; ``generated`` is
    the long generation itself (for the figures, not the report).
    ``next_step_by_feature`` is the next-step error of each feature, in the
    order of ``DataSummary.feature_names``; ``next_step_mse`` is their mean.
    """

    next_step_mse: float
    rollout_mse: dict
    rollout_curve: list
    long: dict
    next_step_by_feature: list
    generated: np.ndarray = field(repr=False, metadata=NOT_IN_REPORT)


@dataclass
class ModelResult:
    """One model of the motion experiment: its metrics, and how it was fitted.

    ``params``, ``n_iter`` and ``final_loss`` are None (and left out of the
    report's JSON) for models that have none, and so is
    ``next_step_by_feature`` for results made without it.
    """

    label: str
    fit_time_s: float
    next_step_mse: float
    rollout_mse: dict
    rollout_curve: list
    long: dict
    params: dict = field(default=None, metadata=OMIT_IF_NONE)
    n_iter: int = field(default=None, metadata=OMIT_IF_NONE)
    final_loss: float = field(default=None, metadata=OMIT_IF_NONE)
    next_step_by_feature: list = field(default=None, metadata=OMIT_IF_NONE)

    @classmethod
    def from_evaluation(cls, evaluation, **info):
        return cls(next_step_mse=evaluation.next_step_mse, rollout_mse=evaluation.rollout_mse,
                   rollout_curve=evaluation.rollout_curve, long=evaluation.long,
                   next_step_by_feature=evaluation.next_step_by_feature, **info)


@dataclass
class DataSummary:
    """The protocol's split, as the report describes it."""

    train_frames: int
    test_frames: int
    validation_frames: int
    n_features: int
    units: str
    gait_feature: str
    real_gait_period: float
    #: The 49 features' channel names, in the order of the protocol's columns.
    feature_names: list = field(default=None, metadata=OMIT_IF_NONE)


@dataclass
class MotionArrays:
    """What the motion figures draw: generations and the real frames around them."""

    #: Model key -> its long generation from the first test frames, (n_generate, 49).
    generated: dict
    #: The GRU's generation from the first frames of the training part (figure 6).
    train_generated: np.ndarray
    train_real: np.ndarray
    test_real: np.ndarray
    protocol: MocapNormalizer
    skeleton: object
    frame_rate: float


@dataclass
class MotionResult:
    """The motion experiment, as the report reads it.

    ``models`` maps a model key (``"zero_velocity"``, ``"ridge_ar"`` and the
    RECURRENT keys) to its :class:`ModelResult`; ``validation`` holds the
    ridge AR's choice on the validation tail.
    """

    data: DataSummary
    validation: dict
    models: dict
    arrays: MotionArrays = field(repr=False, metadata=NOT_IN_REPORT)
    #: The GRU recipe's networks over their seeds, each kind on its own
    #: (:func:`network_kinds`): kind -> metric name -> SeedSummary.
    seeds: dict = field(default=None, metadata=OMIT_IF_NONE)
    #: The Gaussian output's log-likelihoods (a LikelihoodResult).
    likelihood: object = field(default=None, metadata=OMIT_IF_NONE)


def evaluate(forecaster, data, settings, generation_noise=0.0):
    """Every metric of the protocol for one model, on the test part.

    The rollouts feed back the predicted means; the long generation draws
    its frames with ``generation_noise`` (a recurrent model's noise_scale)
    when it is above 0.

    Returns
    -------
    evaluation : Evaluation
    """
    curve = metrics.rollout_mse(forecaster.rollout, data.test, context=settings.seed_length,
                                horizon=settings.horizon)
    seed = data.test[None, : settings.seed_length]
    if generation_noise:
        generated = forecaster.rollout(seed, settings.n_generate, noise_scale=generation_noise,
                                       random_state=settings.random_state)[0]
    else:
        generated = forecaster.rollout(seed, settings.n_generate)[0]
    long = metrics.long_generation_stats(generated, data.real_std, data.gait_feature,
                                         window=settings.long_window)
    by_feature = metrics.teacher_forced_feature_mse(forecaster.next_step, data.test,
                                                    context=settings.seed_length)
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


def _baselines(data, settings, models, generated):
    """Score zero velocity, the ridge AR, the nearest neighbours and their blend.

    The ridge AR's order and penalty, and the neighbours' window and count,
    are chosen on the validation tail. Returns those choices.
    """
    (order, alpha), candidates = select_ridge_ar(
        data.fit_part(), data.validation(), orders=settings.ar_orders, alphas=settings.ar_alphas)
    (window, count), neighbour_scores = select_neighbours(
        data.fit_part(), data.validation(), windows=settings.neighbour_windows,
        n_neighbors=settings.neighbour_counts)
    ridge = RidgeAR(order, alpha).fit(data.train)
    neighbours = NearestNeighbourContinuation(window, count).fit(data.train)
    blend = Blend([neighbours, RidgeARFrames(ridge)],
                  f"mean of the nearest neighbours and the ridge AR({order})")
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
            evaluation, label=model.name, fit_time_s=time.perf_counter() - start, params=params)
    return {"ridge_ar": {"order": order, "alpha": alpha, "candidates": candidates},
            "nearest_neighbours": {"window": window, "n_neighbors": count,
                                   "candidates": neighbour_scores}}


def fit_and_evaluate(model, data, settings, random_state, verbose=False):
    """Fit one recurrent pipeline and score it.

    Returns the ModelResult, the long generation, figure 6's generation and
    the fitted pipeline.
    """
    forecaster, info = fit_recurrent(model, data, settings, verbose=verbose,
                                     random_state=random_state)
    info["label"] = f"{info['label']}, seed {random_state}"
    return (*_score_recurrent(forecaster, info, data, settings), forecaster.pipeline)


def _score_recurrent(forecaster, info, data, settings):
    """A fitted recurrent model's ModelResult, long generation and figure 6's generation."""
    evaluation = evaluate(forecaster, data, settings, settings.generation_noise)
    # Figure 6 seeds with training frames, so its real continuation is long.
    seed = data.train[-1][None, : settings.seed_length]
    train_generated = forecaster.rollout(seed, settings.n_generate,
                                         noise_scale=settings.generation_noise,
                                         random_state=settings.random_state)[0]
    return ModelResult.from_evaluation(evaluation, **info), evaluation.generated, train_generated


def _run_likelihood(data, settings, ridge):
    # The Gaussian GRU: the recipe with likelihood_params, as many networks.
    gaussian = replace(settings, recurrent_params=likelihood.gaussian_params(settings))
    forecaster, info = fit_recurrent("gru", data, gaussian)
    return likelihood.run(data, settings, ridge, forecaster.pipeline, info["fit_time_s"])


def seed_summary(results):
    """Mean and spread over seeds of the metrics the report and targets use."""
    metrics_of = {
        "next_step_mse": lambda r: r.next_step_mse,
        **{key: (lambda r, key=key: r.rollout_mse[key])
           for key in ("h1", "h5", "h10", "h25", "mean_1_25")},
        "std_ratio_median": lambda r: r.long["std_ratio_median"],
        "gait_period": lambda r: r.long["gait_period"],
        "blow_up": lambda r: float(r.long["blow_up"]),
    }
    return {name: SeedSummary.of([get(r) for r in results]) for name, get in metrics_of.items()}


def _data_summary(data):
    return DataSummary(
        train_frames=int(sum(s.shape[0] for s in data.train)),
        test_frames=int(data.test.shape[0]),
        validation_frames=VALIDATION_FRAMES,
        n_features=int(data.test.shape[1]),
        units="z-units: the 49 varying channels z-scored over all 3,826 frames; "
              "each pipeline's own normaliser uses the training frames only",
        gait_feature=GAIT_CHANNEL,
        # The longest stretch of real walking without a seam.
        real_gait_period=metrics.dominant_period(data.train[-1][:, data.gait_feature]),
        feature_names=list(data.feature_names),
    )


def _reuses_the_recipe(settings):
    """Whether the likelihood experiment can score the GRU recipe itself."""
    return (settings.recurrent_params.get("loss") == "gaussian" and "gru" in settings.models
            and not settings.likelihood_params)


def fit_recipe(data, settings, *, n_jobs=1, verbose=False):
    """Fit the GRU recipe (its networks in ``n_jobs`` processes) and score it.

    Returns the recipe's ModelResult, its long generation, figure 6's
    generation, the fitted pipeline, and one ModelResult per network of the
    recipe scored on its own (the recipe itself when it is one network).
    """
    pipeline = make_pipeline("gru", settings)
    if _ensemble_size("gru", settings) > 1:
        pipeline.set_params(regressor__n_jobs=n_jobs)
    forecaster, info = fit_recurrent("gru", data, settings, verbose=verbose,
                                     pipeline=pipeline)
    result, generated, train_generated = _score_recurrent(forecaster, info, data, settings)
    networks = []
    for network, kind in zip(networks_of(pipeline[-1]), network_kinds(settings)):
        alone = PipelineForecaster(
            Pipeline([("normalizer", pipeline[0]), ("regressor", network)]), data.protocol)
        evaluation = evaluate(alone, data, settings, settings.generation_noise)
        networks.append(ModelResult.from_evaluation(
            evaluation, label=f"{RECURRENT['gru'][0]}, one network, seed "
                              f"{network.random_state}, {kind}",
            fit_time_s=info["fit_time_s"], n_iter=int(network.n_iter_),
            final_loss=float(network.loss_curve_[-1])))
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


def _recurrent_tasks(data, settings, ridge, verbose):
    """The fits other than the GRU recipe, as keyword arguments for :func:`run_tasks`."""
    tasks = [dict(function=fit_and_evaluate, model=key, data=data, settings=settings,
                  random_state=settings.random_state, verbose=verbose)
             for key in settings.models if key != "gru"]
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
        the log-likelihoods and, for the figures, the generations and the data.
    """
    say = stage or (lambda text: None)
    data = protocol_data(walking)
    models, generated = {}, {}

    say("baselines: ridge AR(k) and nearest neighbours chosen on the validation tail")
    validation = _baselines(data, settings, models, generated)

    likelihood_result, networks, train_generated = None, [], None
    tasks = _recurrent_tasks(data, settings, validation["ridge_ar"], verbose and n_jobs == 1)
    with ThreadPoolExecutor(max_workers=1) as background:
        # With several processes, the other fits run here beside the recipe's
        # networks: 3 networks in 2 processes leave a core free for the last
        # network's whole fit.
        others = background.submit(run_tasks, _call, tasks, 1) if n_jobs > 1 else None
        if "gru" in settings.models:
            size = _ensemble_size("gru", settings)
            say(f"training the GRU recipe ({size} network(s) in {min(n_jobs, size)} "
                f"process(es)) and {len(tasks)} other recurrent fit(s)")
            models["gru"], generated["gru"], train_generated, pipeline, networks = fit_recipe(
                data, settings, n_jobs=n_jobs, verbose=verbose and n_jobs == 1)
            if _reuses_the_recipe(settings):
                likelihood_result = likelihood.run(data, settings, validation["ridge_ar"],
                                                   pipeline=pipeline,
                                                   fit_time_s=models["gru"].fit_time_s)
        outputs = others.result() if others is not None else run_tasks(_call, tasks, 1)
    if not _reuses_the_recipe(settings):
        likelihood_result = outputs.pop()
    for task, (result, generation, _, _) in zip(tasks, outputs):
        models[task["model"]], generated[task["model"]] = result, generation

    arrays = MotionArrays(generated=generated, train_generated=train_generated,
                          train_real=data.train[-1], test_real=data.test,
                          protocol=data.protocol, skeleton=data.skeleton,
                          frame_rate=data.frame_rate)
    return MotionResult(data=_data_summary(data), validation=validation, models=models,
                        arrays=arrays, seeds=seeds_by_kind(networks, settings),
                        likelihood=likelihood_result)


__all__ = ["Evaluation", "ModelResult", "MotionArrays", "MotionResult", "MotionSettings",
           "PipelineForecaster", "ProtocolData", "evaluate", "protocol_data", "run"]
