"""Changing the frame rate of motion: rotations along great arcs, positions along lines."""

import dataclasses
from numbers import Real

import numpy as np
from sklearn.utils._param_validation import Interval, validate_params

from ._root import absolute_to_ground_invariant, ground_invariant_to_absolute
from ._rotations import expmap_to_quaternion, quaternion_to_expmap, slerp
from .motion import Motion

__all__ = ["resample"]

# Frame times are products of floats; a new frame this close to the last
# recorded one is the last frame itself, not a frame past the end.
_TIME_TOL = 1e-9


def _check_layout(channels):
    arr = np.asarray(channels)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"motion must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim != 2 or arr.shape[1] < 6 or arr.shape[1] % 6:
        raise ValueError(
            "motion must have shape (n_frames, 6 * n_joints) (6 columns per joint), got shape "
            f"{arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError("motion has no frames")
    if not np.all(np.isfinite(arr)):
        raise ValueError("motion contains NaN or infinite values")
    return arr


#: The most new frames per old frame that resampling makes: more is no
#: motion's frame rate, and the frames would not fit in memory.
_MAX_UPSAMPLING = 1000.0


def _step(source_rate, frame_rate):
    """Old frames per new frame, refused where it would make frames without end."""
    step = float(source_rate) / float(frame_rate)
    if not (np.isfinite(step) and step > 0 and 1.0 / step <= _MAX_UPSAMPLING):
        raise ValueError(
            f"resampling from {float(source_rate):.6g} to {float(frame_rate):.6g} frames per "
            f"second would make more than {_MAX_UPSAMPLING:.0f} frames of each one: check "
            "the frame rates"
        )
    return step


def _frame_times(n_frames, step):
    """Positions of the new frames on the old frames' axis (0 .. n_frames - 1)."""
    n_out = int(np.floor((n_frames - 1) / step + _TIME_TOL)) + 1
    return np.minimum(np.arange(n_out) * step, n_frames - 1)


def _resample_absolute(channels, step):
    """Resample channels with an absolute root; ``step`` is old frames per new frame."""
    n_frames = channels.shape[0]
    times = _frame_times(n_frames, step)
    before = np.minimum(np.floor(times).astype(np.int64), n_frames - 1)
    after = np.minimum(before + 1, n_frames - 1)
    fraction = times - before

    per_joint = channels.reshape(n_frames, -1, 6)
    quaternions = expmap_to_quaternion(per_joint[:, :, 0:3])
    turned = slerp(quaternions[before], quaternions[after], fraction[:, None])
    moved = (
        per_joint[before, :, 3:6] * (1.0 - fraction)[:, None, None]
        + per_joint[after, :, 3:6] * fraction[:, None, None]
    )
    out = np.concatenate([quaternion_to_expmap(turned), moved], axis=2)
    return out.reshape(len(times), -1)


@validate_params(
    {
        "motion": [Motion, "array-like"],
        "frame_rate": [Interval(Real, 0, None, closed="neither")],
        "source_rate": [Interval(Real, 0, None, closed="neither"), None],
        "ground_invariant": ["boolean", None],
    },
    prefer_skip_nested_validation=True,
)
def resample(motion, frame_rate, *, source_rate=None, ground_invariant=None):
    """Resample motion to another frame rate.

    Each joint's rotation is interpolated along the great arc between the
    unit quaternions of the two nearest frames (spherical linear
    interpolation, the shorter way round); offsets and the root's position
    are interpolated linearly. The new frames span the same time as the old
    ones: frame ``k`` is at ``k / frame_rate`` seconds, up to the time of the
    last old frame.

    Parameters
    ----------
    motion : Motion or array-like of shape (n_frames, 6 * n_joints)
        A motion as the file readers return it (its frame rate and absolute
        root are known), or channels in the package layout, which then need
        ``source_rate`` and ``ground_invariant``.
    frame_rate : float
        The new frames per second.
    source_rate : float, default=None
        The frames per second of array ``motion``; not used with a
        :class:`Motion`, which knows its own.
    ground_invariant : bool, default=None
        Whether columns 0..5 of array ``motion`` are the ground-invariant root
        ``[phi, theta, dpsi, u, v, z]`` (as in the MIT file) rather than an
        absolute exponential map and position. A ground-invariant root is
        integrated to its absolute form (from heading 0 at the origin),
        resampled, and made ground-invariant again, so its per-frame steps
        scale with the frame rate. Required for arrays.

    Returns
    -------
    resampled : Motion or ndarray of shape (n_resampled, 6 * n_joints)
        The type of ``motion``: a :class:`Motion` with the new frame time (and
        the same skeleton, channel names and End Sites), or an array in the
        root form of the input.

    Notes
    -----
    Slerp is exact for a joint turning at constant angular velocity about a
    fixed axis (by less than half a turn per old frame), and linear
    interpolation is exact for constant velocity; resampling to a rate that
    divides the old one by a whole number ``n`` keeps every ``n``-th frame.
    Rotations come back with angles in ``[0, pi]``.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import resample
    >>> channels = np.zeros((5, 6))
    >>> channels[:, 2] = np.linspace(0.0, 1.0, 5)   # turning about z, 0.25 rad a frame
    >>> channels[:, 3] = np.arange(5) * 10.0         # 10 mm forward a frame
    >>> out = resample(channels, 60.0, source_rate=120.0, ground_invariant=False)
    >>> out[:, [2, 3]]
    array([[ 0. ,  0. ],
           [ 0.5, 20. ],
           [ 1. , 40. ]])
    """
    if isinstance(motion, Motion):
        if source_rate is not None or ground_invariant:
            raise ValueError(
                "a Motion knows its frame rate and has an absolute root: pass source_rate "
                "and ground_invariant only with arrays"
            )
        channels = _resample_absolute(
            _check_layout(motion.channels), _step(motion.frame_rate, frame_rate)
        )
        return dataclasses.replace(motion, channels=channels, frame_time=1.0 / float(frame_rate))

    if source_rate is None or ground_invariant is None:
        raise ValueError(
            "resampling an array needs its frame rate (source_rate) and whether its root is "
            "ground-invariant (ground_invariant=True or False)"
        )
    channels = _check_layout(motion)
    step = _step(source_rate, frame_rate)
    if not ground_invariant:
        return _resample_absolute(channels, step)
    if channels.shape[0] < 2 or _frame_times(channels.shape[0], step).size < 2:
        raise ValueError(
            "a ground-invariant root describes steps between frames: resampling needs at least "
            "2 frames before and after"
        )
    absolute = _resample_absolute(ground_invariant_to_absolute(channels), step)
    return absolute_to_ground_invariant(absolute)
