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
from dataclasses import dataclass, field

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import Pipeline

from ..preprocessing import MocapNormalizer
from ..regressors import GRUSequenceRegressor, TanhSequenceRegressor
from . import metrics
from .baselines import RidgeAR, ZeroVelocity, select_ridge_ar
from .results import NOT_IN_REPORT, OMIT_IF_NONE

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
# mean rollout error over h = 1..25 and the next-step error (three seeds),
# with the long generation's amplitude as a check: predict the change from the
# last frame, noise on the inputs, 25 steps of every minibatch generated from
# the model's own outputs, weight decay, windows of 100 steps starting every
# 50, and 80 epochs at a learning rate of 0.001 (better on every seed than 40
# epochs at 0.003).
_RECURRENT_PARAMS = {
    "hidden_size": 120,
    "residual": True,
    "input_noise": 0.1,
    "rollout_steps": 25,
    "alpha": 1e-3,
    "learning_rate_init": 0.001,
    "batch_size": 8,
    "window_length": 100,
    "window_stride": 50,
    "max_iter": 80,
    "n_iter_no_change": 1000,
}


@dataclass(frozen=True)
class MotionSettings:
    """What the motion experiment trains and generates.

    The defaults are the full run; :meth:`quick` is a small version that
    exercises every stage.
    """

    recurrent_params: dict = field(default_factory=lambda: dict(_RECURRENT_PARAMS))
    models: tuple = tuple(RECURRENT)
    random_state: int = 0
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
                   gif_step=10)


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
    skeleton: object
    frame_rate: float

    def fit_part(self):
        """The training part without the validation tail (protocol units)."""
        *first, last = self.train
        return [*first, last[: -VALIDATION_FRAMES]]

    def validation(self):
        return self.train[-1][-VALIDATION_FRAMES:]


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

    def rollout(self, seeds, n_steps):
        return self._from_model(self.pipeline[-1].sample(self._to_model(seeds), n_steps))


def label(model, settings):
    """A recurrent model's name with its size, e.g. "GRU, 120 units"."""
    return f"{RECURRENT[model][0]}, {settings.recurrent_params['hidden_size']} units"


def make_pipeline(model, settings):
    """An unfitted ``Pipeline([MocapNormalizer(), regressor])``; model is a RECURRENT key."""
    _, cls = RECURRENT[model]
    params = dict(settings.recurrent_params)
    return Pipeline([
        ("normalizer", MocapNormalizer()),
        ("regressor", cls(random_state=settings.random_state, **params)),
    ])


def fit_recurrent(model, data, settings, *, verbose=False):
    """Fit one recurrent pipeline on the raw training part; returns (forecaster, info)."""
    pipeline = make_pipeline(model, settings)
    pipeline.set_params(regressor__verbose=verbose)
    start = time.perf_counter()
    with warnings.catch_warnings():
        # The number of epochs is a chosen hyper-parameter, so reaching it is expected.
        warnings.simplefilter("ignore", ConvergenceWarning)
        pipeline.fit(data.raw_train)
    regressor = pipeline[-1]
    info = {
        "label": label(model, settings),
        "params": {k: v for k, v in regressor.get_params().items()
                   if k in settings.recurrent_params},
        "fit_time_s": time.perf_counter() - start,
        "n_iter": int(regressor.n_iter_),
        "final_loss": float(regressor.loss_curve_[-1]),
    }
    return PipelineForecaster(pipeline, data.protocol), info


@dataclass
class Evaluation:
    """Every metric of the protocol for one model on the test part.

    ``rollout_mse`` has ``h1``, ``h5``, ``h10``, ``h25`` and ``mean_1_25``;
    ``rollout_curve`` is h = 1..25; ``long`` comes from
    :func:`~skgru.reproduce.metrics.long_generation_stats`; ``generated`` is
    the long generation itself (for the figures, not the report).
    """

    next_step_mse: float
    rollout_mse: dict
    rollout_curve: list
    long: dict
    generated: np.ndarray = field(repr=False, metadata=NOT_IN_REPORT)


@dataclass
class ModelResult:
    """One model of the motion experiment: its metrics, and how it was fitted.

    ``params``, ``n_iter`` and ``final_loss`` are None (and left out of the
    report's JSON) for models that have none.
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

    @classmethod
    def from_evaluation(cls, evaluation, **info):
        return cls(next_step_mse=evaluation.next_step_mse, rollout_mse=evaluation.rollout_mse,
                   rollout_curve=evaluation.rollout_curve, long=evaluation.long, **info)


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


def evaluate(forecaster, data, settings):
    """Every metric of the protocol for one model, on the test part.

    Returns
    -------
    evaluation : Evaluation
    """
    curve = metrics.rollout_mse(forecaster.rollout, data.test, context=settings.seed_length,
                                horizon=settings.horizon)
    seed = data.test[None, : settings.seed_length]
    generated = forecaster.rollout(seed, settings.n_generate)[0]
    long = metrics.long_generation_stats(generated, data.real_std, data.gait_feature,
                                         window=settings.long_window)
    return Evaluation(
        next_step_mse=metrics.teacher_forced_mse(forecaster.next_step, data.test,
                                                 context=settings.seed_length),
        rollout_mse={
            **{f"h{h}": float(curve[h - 1]) for h in metrics.HORIZONS if h <= settings.horizon},
            "mean_1_25": float(curve.mean()),
        },
        rollout_curve=[float(v) for v in curve],
        long=long,
        generated=generated,
    )


def _baselines(data, settings, models, generated):
    """Score the zero-velocity and ridge AR baselines; returns the ridge AR's choice."""
    (order, alpha), candidates = select_ridge_ar(
        data.fit_part(), data.validation(), orders=settings.ar_orders, alphas=settings.ar_alphas)
    baselines = {
        "zero_velocity": (ZeroVelocity().fit(data.train), None),
        "ridge_ar": (RidgeAR(order, alpha).fit(data.train), {"order": order, "alpha": alpha}),
    }
    for key, (model, params) in baselines.items():
        start = time.perf_counter()
        evaluation = evaluate(model, data, settings)
        generated[key] = evaluation.generated
        models[key] = ModelResult.from_evaluation(
            evaluation, label=model.name, fit_time_s=time.perf_counter() - start, params=params)
    return {"ridge_ar": {"order": order, "alpha": alpha, "candidates": candidates}}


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
    )


def run(walking, settings, *, stage=None, verbose=False):
    """The whole motion experiment.

    Parameters
    ----------
    walking : Bunch
        From :func:`~skgru.datasets.load_mit_walking`.
    settings : MotionSettings
    stage : callable, default=None
        Called with a short description as each step starts (progress).
    verbose : bool, default=False
        Show the recurrent models' epoch progress bars.

    Returns
    -------
    result : MotionResult
        The split, the ridge AR choice, every model's metrics and, for the
        figures, the generations and the data.
    """
    say = stage or (lambda text: None)
    data = protocol_data(walking)
    models, generated, train_generated = {}, {}, None

    say("baselines: ridge AR(k) chosen on the validation tail")
    validation = _baselines(data, settings, models, generated)

    for key in settings.models:
        say(f"training the {label(key, settings)} on next-frame prediction")
        forecaster, info = fit_recurrent(key, data, settings, verbose=verbose)
        say(f"scoring the {label(key, settings)} (teacher forcing, rollouts, "
            f"{settings.n_generate} generated frames)")
        evaluation = evaluate(forecaster, data, settings)
        generated[key] = evaluation.generated
        if key == "gru":
            # Figure 6 seeds with training frames, so its real continuation is long.
            seed = data.train[-1][None, : settings.seed_length]
            train_generated = forecaster.rollout(seed, settings.n_generate)[0]
        models[key] = ModelResult.from_evaluation(evaluation, **info)

    arrays = MotionArrays(generated=generated, train_generated=train_generated,
                          train_real=data.train[-1], test_real=data.test,
                          protocol=data.protocol, skeleton=data.skeleton,
                          frame_rate=data.frame_rate)
    return MotionResult(data=_data_summary(data), validation=validation, models=models,
                        arrays=arrays)


__all__ = ["Evaluation", "ModelResult", "MotionArrays", "MotionResult", "MotionSettings",
           "PipelineForecaster", "ProtocolData", "evaluate", "protocol_data", "run"]
