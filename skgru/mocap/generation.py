"""New motion from a fitted next-frame model, continuing a seed motion."""

import copy
import dataclasses
from numbers import Integral, Real

import numpy as np
from sklearn.utils._param_validation import Interval, validate_params

from ._rotations import expmap_to_matrix
from .motion import Motion

__all__ = ["generate_motion"]


def _split_model(model):
    """The preprocessing part and the sequence model of a fitted pipeline."""
    steps = getattr(model, "steps", None)
    if not steps or len(steps) < 2 or not hasattr(steps[-1][1], "sample"):
        raise TypeError(
            "model must be a fitted Pipeline whose last step generates (has sample(), "
            "such as GRUSequenceRegressor) after a MocapNormalizer, got "
            f"{type(model).__name__}"
        )
    preprocessing = copy.deepcopy(model[:-1])
    if not hasattr(preprocessing, "inverse_transform"):
        raise TypeError("the steps before the sequence model must have inverse_transform")
    return preprocessing, steps[-1][1]


def _start_at_seed(preprocessing, first_frame):
    """Make the normalisers integrate the root from where the seed starts."""
    forward = expmap_to_matrix(first_frame[0:3])[:, 0]
    heading = float(np.arctan2(forward[1], forward[0]))
    for _, step in preprocessing.steps:
        if getattr(step, "root_transform", False):
            step.set_params(
                initial_heading=heading,
                initial_position=(float(first_frame[3]), float(first_frame[4])),
            )


@validate_params(
    {
        "model": "no_validation",
        "seed": [Motion],
        "n_frames": [Interval(Integral, 1, None, closed="left")],
        "seed_frames": [Interval(Integral, 1, None, closed="left")],
        "noise_scale": [Interval(Real, 0, None, closed="left")],
        "random_state": ["random_state"],
        "include_seed": ["boolean"],
    },
    prefer_skip_nested_validation=True,
)
def generate_motion(
    model,
    seed,
    n_frames,
    *,
    seed_frames=50,
    noise_scale=0.0,
    noise_correlation=0.0,
    random_state=None,
    include_seed=False,
):
    """Generate motion that continues the first frames of a seed motion.

    The seed's first ``seed_frames`` frames go through the model's
    preprocessing and its sequence model, which then feeds its own outputs
    back (:meth:`~skgru.GRUSequenceRegressor.sample`); the result is mapped
    back to channels (``inverse_transform``) with the root continuing from
    where the seed starts, so the new motion can be written, drawn or
    compared with the seed in the seed's own coordinates.

    Parameters
    ----------
    model : Pipeline
        Fitted ``Pipeline([MocapNormalizer(root_transform=True),
        GRUSequenceRegressor(...)])`` (or any pipeline of invertible steps
        ending in a model with ``sample``), trained with ``y=None`` on
        motion of the seed's skeleton at the seed's frame rate.
    seed : Motion
        The motion to continue (absolute root, as the readers return it).
    n_frames : int
        Number of frames to generate.
    seed_frames : int, default=50
        Number of the seed's first frames the model sees.
    noise_scale : float, default=0.0
        Noise added to each generated frame, in units of the model's residual
        standard deviation; 0 generates deterministically.
    noise_correlation : float in [-1, 1] or "fitted", default=0.0
        How each frame's noise carries over to the next (the model's
        ``sample(noise_correlation=...)``); 0 draws each frame's on its own.
    random_state : int, RandomState instance or None, default=None
        Seeds the noise.
    include_seed : bool, default=False
        Whether the result starts with the ``seed_frames`` seed frames (as the
        model reconstructs them) before the generated ones.

    Returns
    -------
    motion : Motion
        The seed's skeleton, frame time, channel names and End Sites with
        ``n_frames`` new frames (``seed_frames + n_frames`` with
        ``include_seed``).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.pipeline import make_pipeline
    >>> from skgru import GRUSequenceRegressor, MocapNormalizer
    >>> from skgru.mocap import Motion, Skeleton, generate_motion
    >>> skel = Skeleton(["hips", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]])
    >>> channels = skel.rest_channels(60)
    >>> channels[:, 3] = 10.0 * np.arange(60)              # walking forward
    >>> channels[:, 5] = 900.0
    >>> channels[:, 7] = 0.5 * np.sin(np.arange(60) / 5)   # a swinging knee
    >>> walk = Motion(skel, channels, 1 / 30, ((),) * 2)
    >>> model = make_pipeline(MocapNormalizer(root_transform=True),
    ...                       GRUSequenceRegressor(hidden_size=4, max_iter=2, random_state=0))
    >>> model = model.fit([walk.channels])
    >>> generate_motion(model, walk, 25, seed_frames=20).n_frames
    25
    """
    preprocessing, regressor = _split_model(model)
    channels = np.asarray(seed.channels, dtype=np.float64)
    expected = getattr(preprocessing, "n_features_in_", channels.shape[1])
    if channels.shape[1] != expected:
        raise ValueError(
            f"the seed has {channels.shape[1]} channels but the model was trained on {expected} "
            "(motion of another skeleton?)"
        )
    if channels.shape[0] < seed_frames:
        raise ValueError(
            f"the seed has {channels.shape[0]} frames, fewer than seed_frames={seed_frames}"
        )
    if channels.shape[0] < 2 and any(
        getattr(step, "root_transform", False) for _, step in preprocessing.steps
    ):
        raise ValueError(
            "the seed has 1 frame, and the model's root_transform makes the root's "
            "steps from one frame to the next: it needs a seed of at least 2 frames"
        )
    _start_at_seed(preprocessing, channels[0])
    # The whole seed is transformed, so its last used frame still sees the
    # step to the frame after it.
    features = preprocessing.transform([channels])[0][:seed_frames]
    # Passed only when used, so that any model with sample() can generate.
    correlated = {} if noise_correlation == 0 else {"noise_correlation": noise_correlation}
    new = regressor.sample(
        features[None], n_frames, noise_scale=noise_scale, random_state=random_state, **correlated
    )[0]
    frames = preprocessing.inverse_transform([np.concatenate([features, new])])[0]
    if not include_seed:
        frames = frames[seed_frames:]
    return dataclasses.replace(seed, channels=np.ascontiguousarray(frames))
