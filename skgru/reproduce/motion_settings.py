"""What the motion experiment trains and generates: :class:`MotionSettings`.

The GRU's parameters are the library's motion recipe
(:mod:`skgru.recipes`); how it and the generation noise were chosen, with the
numbers, is in the user guide (*Choosing parameters*).
"""

from dataclasses import dataclass, field

from ..forecasting import metrics
from ..recipes import MOTION_ENSEMBLE_SIZE, motion_member_params, motion_params
from ..regressors import GRUSequenceRegressor, TanhSequenceRegressor

#: The recurrent models, by stable key: (name, class).
RECURRENT = {
    "gru": ("GRU", GRUSequenceRegressor),
    "tanh": ("tanh RNN", TanhSequenceRegressor),
}


def _forecasting_changes():
    """What the recipe for forecasting changes from the recipe's parameters."""
    generating, forecasting = motion_params(), motion_params(forecasting=True)
    return {k: v for k, v in forecasting.items() if generating.get(k) != v}


@dataclass(frozen=True)
class MotionSettings:
    """What the motion experiment trains and generates.

    The defaults are the full run; :meth:`quick` is a small version that
    exercises every stage.
    """

    recurrent_params: dict = field(default_factory=motion_params)
    models: tuple = tuple(RECURRENT)
    random_state: int = 0
    #: The GRU recipe is the mean of this many networks fitted with different
    #: seeds (a SeedEnsembleRegressor; 1 is a single network), its networks
    #: fitted in parallel; each network is also scored on its own, and their
    #: mean and spread (each kind of ``member_params`` apart) are the report's
    #: figures over seeds.
    ensemble_size: int = MOTION_ENSEMBLE_SIZE
    #: What the networks of the recipe change from ``recurrent_params``, in
    #: turn (SeedEnsembleRegressor's ``member_params``): with 6 networks, 4
    #: are trained with teacher forcing alone and 2 with rollouts. Empty:
    #: every network is ``recurrent_params``.
    member_params: tuple = tuple(motion_member_params())
    #: The long generation of the recurrent models draws each frame from the
    #: predicted Gaussian with this noise_scale (0 feeds back the means): the
    #: largest with no blow-up in any draw of the recipe on the validation
    #: tail. The rollout errors always score the means.
    generation_noise: float = 0.5
    #: What the likelihood experiment's Gaussian GRU changes from the recipe
    #: (``recurrent_params``), as many networks as the recipe; empty scores the
    #: recipe itself.
    likelihood_params: dict = field(default_factory=dict)
    #: What the recipe for forecasting changes on the fitted recipe's networks
    #: (``motion_params(forecasting=True)`` against ``motion_params()``); it
    #: is scored beside the recipe on the same fits. Empty leaves it out.
    forecasting_changes: dict = field(default_factory=_forecasting_changes)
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
    #: Seed points of the samples' coverage: every this many frames of the test part.
    coverage_stride: int = 25

    @classmethod
    def quick(cls):
        params = dict(motion_params(), hidden_size=16, max_iter=2)
        return cls(
            recurrent_params=params,
            n_generate=150,
            long_window=(50, 150),
            ar_orders=(1, 3),
            ar_alphas=(1.0,),
            filmstrip_frames=(100, 110, 120),
            gif_step=10,
            coverage_stride=275,
            neighbour_windows=(5,),
            neighbour_counts=(20,),
            ensemble_size=4,
        )
