"""The motion experiment's results, as the report reads them."""

from dataclasses import dataclass, field

import numpy as np

from ..forecasting import metrics
from ..forecasting.mit_protocol import GAIT_CHANNEL, VALIDATION_FRAMES
from ..preprocessing import MocapNormalizer
from .results import NOT_IN_REPORT, OMIT_IF_NONE, SeedSummary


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
        return cls(
            next_step_mse=evaluation.next_step_mse,
            rollout_mse=evaluation.rollout_mse,
            rollout_curve=evaluation.rollout_curve,
            long=evaluation.long,
            next_step_by_feature=evaluation.next_step_by_feature,
            **info,
        )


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
    #: The real training frames' own tails, beside which a generation's
    #: blow-up reads: their largest magnitude, how many of them have a value
    #: beyond ``metrics.BLOW_UP``, and in which channels.
    train_max_abs: float = field(default=None, metadata=OMIT_IF_NONE)
    train_frames_beyond: int = field(default=None, metadata=OMIT_IF_NONE)
    train_channels_beyond: list = field(default=None, metadata=OMIT_IF_NONE)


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
    #: The recipe for forecasting beside the recipe (a ForecastingResult).
    forecasting: object = field(default=None, metadata=OMIT_IF_NONE)


def seed_summary(results):
    """Mean and spread over seeds of the metrics the report and targets use."""
    metrics_of = {
        "next_step_mse": lambda r: r.next_step_mse,
        **{
            key: (lambda r, key=key: r.rollout_mse[key])
            for key in ("h1", "h5", "h10", "h25", "mean_1_25")
        },
        "std_ratio_median": lambda r: r.long["std_ratio_median"],
        "gait_period": lambda r: r.long["gait_period"],
        "blow_up": lambda r: float(r.long["blow_up"]),
    }
    return {name: SeedSummary.of([get(r) for r in results]) for name, get in metrics_of.items()}


def data_summary(data):
    """The split of :class:`~skgru.forecasting.ProtocolData` as the report describes it."""
    train = np.abs(np.concatenate(data.train))
    beyond = train > metrics.BLOW_UP
    n_train, n_test = int(sum(s.shape[0] for s in data.train)), int(data.test.shape[0])
    return DataSummary(
        train_frames=n_train,
        test_frames=n_test,
        validation_frames=VALIDATION_FRAMES,
        n_features=int(data.test.shape[1]),
        units=f"z-units: the {data.test.shape[1]} varying channels z-scored over all "
        f"{n_train + n_test:,} frames; each pipeline's own normaliser uses the training "
        "frames only",
        gait_feature=GAIT_CHANNEL,
        # The longest stretch of real walking without a seam.
        real_gait_period=metrics.dominant_period(data.train[-1][:, data.gait_feature]),
        feature_names=list(data.feature_names),
        train_max_abs=float(train.max()),
        train_frames_beyond=int(beyond.any(axis=1).sum()),
        train_channels_beyond=[
            name for name, tail in zip(data.feature_names, beyond.any(axis=0)) if tail
        ],
    )
