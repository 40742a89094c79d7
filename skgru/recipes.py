"""Recipes: tuned, complete model configurations for a task.

A recipe sets every parameter of the model, so that it does not move when an
estimator's defaults change. Left to the caller are only those of where and
how a fit runs (``dtype``, ``device``, ``n_threads``, ``verbose``,
``random_state``, ``warm_start``), ``n_components`` and ``momentum``, which a
single Gaussian and Adam do not use, and the GRU's ``reset_after`` (its
default, the formulation of torch's ``nn.GRU``), which the tanh networks that
``skgru reproduce`` fits with the same parameters do not have.

The motion recipe is what ``skgru train`` fits on motion files and what
``skgru reproduce`` reports on the MIT walking data; how it was chosen, with
the numbers, is in the user guide (*Choosing parameters*).
"""

from numbers import Integral

from sklearn.pipeline import Pipeline
from sklearn.utils._param_validation import validate_params

from ._validation import StrictInterval
from .ensemble import SeedEnsembleRegressor
from .preprocessing import MocapNormalizer
from .regressors import GRUSequenceRegressor

# Chosen on the validation tail of the MIT walking data (frames [2002, 2502)
# of sequence 3) by the next-step error and the mean rollout error over 1 to
# 25 frames, never on the test part; the pull toward the mean on the samples
# of held-out CMU training takes.
_MOTION_PARAMS = {
    "hidden_size": 120,
    "num_layers": 1,
    "residual": True,
    # Frames that stray from the data are drawn back toward the mean: without
    # the pull, samples of motion with few takes add up every change.
    "mean_reversion": 0.05,
    "calibrate_std": False,
    "input_noise": 0.0,
    "rollout_steps": 25,
    "alpha": 1e-3,
    "solver": "adam",
    "learning_rate_init": 0.002,
    "learning_rate": "cosine",
    "batch_size": 8,
    "window_length": 100,
    "window_stride": "auto",
    # The recipe was chosen with every step of a window in the loss.
    "burn_in": 0,
    "max_iter": 200,
    "tol": 1e-4,
    "n_iter_no_change": 20,
    "early_stopping": True,
    "validation_fraction": 0.1,
    "max_grad_norm": 1.0,
    "loss": "gaussian",
    # Unused by a Gaussian network; set so that the recipe is complete.
    "epsilon": 1.0,
    "input_differences": True,
    "rollout_weight": 1.0,
    # Rollouts that go on from the network's own draws teach its means to
    # recover from the frames that sampling feeds back. Draws a little
    # narrower than sampling's pull the samples back less hard, so that they
    # keep more of the real motion's spread and still stay within the data.
    "rollout_noise_scale": 0.75,
    "rollout_noise_correlation": 0.0,
    # An ensemble's mean already averages out its networks' noise.
    "ema_momentum": 0.0,
    # Samples that draw every frame on its own stay within the data over
    # thousands of frames; the forecasting recipe below carries errors over.
    "error_model": "independent",
}

# On motion a network has not seen, its one-step errors run on from frame to
# frame. Taking the last known error into the next frames' means sharpens the
# forecasts of the next few hundred milliseconds, but samples then carry
# their errors over too, and stray further. The networks are fitted the same.
_FORECASTING = {"error_model": "ar1"}

# Teacher-forced networks are the sharpest one step ahead, rollout-trained
# ones the steadiest when they generate; the mean of both kinds is both.
# Draws fed back in training cost next-step accuracy, which the larger
# teacher-forced share wins back.
_TEACHER_FORCED = {"rollout_steps": 0, "input_noise": 0.05}
_MOTION_MEMBER_PARAMS = (_TEACHER_FORCED, _TEACHER_FORCED, {})

#: The number of networks that the motion recipe averages.
MOTION_ENSEMBLE_SIZE = 6


@validate_params({"forecasting": ["boolean"]}, prefer_skip_nested_validation=True)
def motion_params(*, forecasting=False):
    """The parameters of one network of the motion recipe.

    Parameters
    ----------
    forecasting : bool, default=False
        False gives the recipe for generating motion: its samples draw every
        frame on its own. True gives the recipe for forecasting: the same
        networks, fitted the same way, whose predictions take in each
        one-step error they have seen (``error_model="ar1"``), which
        sharpens the forecasts of the next frames and their distribution
        but lets samples stray further. A fitted model changes from one to
        the other with ``set_params(error_model=...)`` on its networks.

    Returns
    -------
    params : dict
        Keyword arguments for :class:`~skgru.GRUSequenceRegressor` (a new
        dict on every call; changing it changes nothing here).

    Examples
    --------
    >>> from skgru.recipes import motion_params
    >>> params = motion_params()
    >>> params["hidden_size"], params["loss"], params["error_model"]
    (120, 'gaussian', 'independent')
    >>> motion_params(forecasting=True)["error_model"]
    'ar1'
    """
    return {**_MOTION_PARAMS, **(_FORECASTING if forecasting else {})}


def motion_member_params():
    """What the recipe's networks change from :func:`motion_params`, in turn.

    The ``member_params`` of the recipe's
    :class:`~skgru.SeedEnsembleRegressor`: with 6 networks, 4 are trained
    with teacher forcing alone (with a little input noise) and 2 with
    rollouts that feed back their own draws.

    Returns
    -------
    member_params : list of dict

    Examples
    --------
    >>> from skgru.recipes import motion_member_params
    >>> motion_member_params()
    [{'rollout_steps': 0, 'input_noise': 0.05}, {'rollout_steps': 0, 'input_noise': 0.05}, {}]
    """
    return [dict(changes) for changes in _MOTION_MEMBER_PARAMS]


@validate_params(
    {
        "n_estimators": [StrictInterval(Integral, 1, None, closed="left")],
        "root_transform": ["boolean"],
        "random_state": ["random_state"],
    },
    prefer_skip_nested_validation=True,
)
def make_motion_pipeline(*, n_estimators=1, root_transform=False, random_state=None, **params):
    """An unfitted motion model: ``Pipeline([MocapNormalizer(), regressor])``.

    Parameters
    ----------
    n_estimators : int, default=1
        1 gives one :class:`~skgru.GRUSequenceRegressor` with
        :func:`motion_params`; more give the mean of that many networks
        fitted with different seeds (a :class:`~skgru.SeedEnsembleRegressor`
        whose members alternate as :func:`motion_member_params` says).
        :data:`MOTION_ENSEMBLE_SIZE` is the recipe's.
    root_transform : bool, default=False
        The normaliser's ``root_transform``: True for motion whose root
        holds an absolute position and heading (BVH, ASF/AMC files), False
        for data already in the ground-invariant form (the MIT loader's).
    random_state : int, RandomState instance or None, default=None
        The network's seed, or the ensemble's, which draws its members'.
    **params
        Parameters of the network that replace the recipe's (for an
        ensemble, of its template ``estimator``). The members' variants,
        :func:`motion_member_params`, are set over them: with 6 networks, a
        ``rollout_steps`` or ``input_noise`` given here holds for the 2 whose
        variant leaves it alone; set ``member_params`` on the ensemble to
        change that.

    Returns
    -------
    pipeline : Pipeline
        Steps ``"normalizer"`` and ``"regressor"``.

    Examples
    --------
    >>> from skgru.recipes import make_motion_pipeline
    >>> model = make_motion_pipeline(hidden_size=8, max_iter=2, random_state=0)
    >>> model.named_steps["regressor"].hidden_size
    8
    >>> ensemble = make_motion_pipeline(n_estimators=6)
    >>> ensemble.named_steps["regressor"].n_estimators
    6
    """
    network_params = {**_MOTION_PARAMS, **params}
    if n_estimators == 1:
        regressor = GRUSequenceRegressor(random_state=random_state, **network_params)
    else:
        regressor = SeedEnsembleRegressor(
            GRUSequenceRegressor(**network_params),
            n_estimators=n_estimators,
            member_params=motion_member_params(),
            random_state=random_state,
        )
    normalizer = MocapNormalizer(root_transform=root_transform)
    return Pipeline([("normalizer", normalizer), ("regressor", regressor)])


__all__ = ["MOTION_ENSEMBLE_SIZE", "make_motion_pipeline", "motion_member_params", "motion_params"]
