"""Error measures of predicted joint rotations: Euler-angle and rotation-angle distance.

Motion-prediction papers on Human3.6M (Martinez, Black and Romero, CVPR 2017)
and on the CMU benchmark of Li, Zhang, Lee and Lee (CVPR 2018) score a
predicted frame by converting every exponential-map rotation of prediction and
truth to Euler angles, ignoring the root (position and rotation) and the
columns that do not move, and taking the Euclidean distance over the rest.
This module computes that number with the conversion those papers use, so that
results can be set beside theirs. Euler angles change fast near gimbal lock
(a middle angle near a quarter turn), where a small rotation of a joint can
move its first and last angles by radians; the angle of the rotation between
prediction and truth (:func:`rotation_angle_error`) does not depend on a
choice of angles. It is plain numpy.
"""

import numpy as np
from sklearn.utils._param_validation import validate_params

from ._rotations import expmap_to_matrix, expmap_to_quaternion, matrix_to_euler

__all__ = ["euler_angle_error", "expmap_frames_to_euler", "rotation_angle_error"]

# A column whose truth varies less than this over a window does not count: the
# literature's threshold (in radians), which drops joints without freedom.
_MOVING_STD = 1e-4

# Columns 0..5 are the root's position and rotation: zeroed in prediction and
# truth before the distance, so neither counts.
_ROOT_COLUMNS = 6


def _check_frames(x, name):
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim < 1 or arr.shape[-1] == 0 or arr.shape[-1] % 3:
        raise ValueError(
            f"{name} must have a multiple of 3 columns (triplets of position or "
            f"exponential-map rotation), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def _check_pair(predicted, true):
    """``predicted`` and ``true`` as float arrays of one shape of 2 or 3 axes."""
    predicted = _check_frames(predicted, "predicted")
    true = _check_frames(true, "true")
    if predicted.shape != true.shape:
        raise ValueError(
            f"predicted and true must have the same shape, got {predicted.shape} and {true.shape}"
        )
    if true.ndim not in (2, 3):
        raise ValueError(
            "predicted and true must have shape (n_frames, n_columns) or "
            f"(n_windows, n_frames, n_columns), got shape {true.shape}"
        )
    if true.shape[-2] == 0:
        raise ValueError(f"true has no frames (shape {true.shape})")
    if true.shape[-1] <= _ROOT_COLUMNS:
        raise ValueError(
            f"predicted and true must have more than {_ROOT_COLUMNS} columns (the "
            f"root's position and rotation, which do not count, then the joints), "
            f"got {true.shape[-1]}"
        )
    return predicted, true


def _check_observed(observed, true):
    """``observed``, which must be shaped as ``true`` but for its frames."""
    observed = _check_frames(observed, "observed")
    if observed.ndim != true.ndim or (
        observed.shape[:-2] + observed.shape[-1:] != true.shape[:-2] + true.shape[-1:]
    ):
        raise ValueError(
            "observed must have the shape of true but for the number of frames, "
            f"got {observed.shape} for true of shape {true.shape}"
        )
    return observed


@validate_params({"frames": ["array-like"]}, prefer_skip_nested_validation=True)
def expmap_frames_to_euler(frames):
    """Convert frames of exponential maps to the Euler angles of the field's code.

    Every column triplet but the first is an exponential-map rotation and
    becomes three Euler angles; the first triplet (the root position) is copied
    as it is.

    Parameters
    ----------
    frames : array-like of shape (..., n_columns)
        Frames in radians, ``n_columns`` a multiple of 3 (117 for the CMU
        benchmark: the root position, then 38 rotations).

    Returns
    -------
    euler : ndarray of shape (..., n_columns)
        The same frames with every rotation triplet replaced by its angles
        ``(E1, E2, E3)``.

    Raises
    ------
    ValueError
        If the number of columns is not a multiple of 3, or a value is NaN or
        infinite.

    See Also
    --------
    euler_angle_error : The distance that these angles are compared by.
    skgru.mocap.matrix_to_euler : Euler angles of rotation matrices, any order.

    Notes
    -----
    The angles are those of the ``rotmat2euler`` function that the evaluation
    code of Martinez et al. and of Li et al. uses: for the matrix ``R`` of the
    exponential map (Rodrigues' formula),
    ``E1 = atan2(R[1, 2], R[2, 2])``, ``E2 = -arcsin(R[0, 2])``,
    ``E3 = atan2(R[0, 1], R[0, 0])``. If ``R = Rx(a) Ry(b) Rz(c)`` (intrinsic
    XYZ) these are ``(-a, -b, -c)``, which is how they are computed here:
    ``-matrix_to_euler(R, "XYZ")``. The two agree to rounding error except at
    gimbal lock (``R[0, 2] = +-1`` exactly), where only the sum of the first
    and last angles is defined: this function puts it in the last angle, the
    field's code in the first.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import expmap_frames_to_euler
    >>> frame = np.array([1.0, 2.0, 3.0, 0.5, 0.0, 0.0])  # position, 0.5 rad about x
    >>> expmap_frames_to_euler(frame) + 0.0  # + 0.0 turns -0.0 into 0.0
    array([ 1. ,  2. ,  3. , -0.5,  0. ,  0. ])
    """
    frames = _check_frames(frames, "frames")
    # The number of triplets from the width: -1 cannot be resolved for no frames.
    triplets = frames.reshape(frames.shape[:-1] + (frames.shape[-1] // 3, 3))
    euler = -matrix_to_euler(expmap_to_matrix(triplets[..., 1:, :]), "XYZ")
    out = np.concatenate([triplets[..., :1, :], euler], axis=-2)
    return out.reshape(frames.shape)


@validate_params(
    {"predicted": ["array-like"], "true": ["array-like"], "observed": ["array-like", None]},
    prefer_skip_nested_validation=True,
)
def euler_angle_error(predicted, true, *, observed=None):
    """Euclidean distance in Euler angles per predicted frame, as the papers score it.

    Prediction and truth are converted to Euler angles
    (:func:`expmap_frames_to_euler`); the root's position and rotation
    (columns 0 to 5) are set to 0; of the other columns, only those whose
    truth moves in the window (standard deviation over its frames above
    1e-4) count; the error of a frame is the Euclidean norm of the difference
    over those columns. The benchmarks report its mean over the test windows,
    ``euler_angle_error(predicted, true).mean(axis=0)``.

    Parameters
    ----------
    predicted : array-like of shape (n_frames, n_columns) or (n_windows, n_frames, n_columns)
        Predicted frames: raw exponential maps in radians (not z-scored), the
        first triplet the root position; ``n_columns`` a multiple of 3 and
        above 6 (117 for the CMU benchmark).
    true : array-like of the same shape as ``predicted``
        The true frames.
    observed : array-like of shape (n_seed, n_columns) or (n_windows, n_seed, n_columns), \
            default=None
        True frames seen before the predicted ones (the seed), used only to
        choose the columns: when given, a column counts if it moves over
        ``observed`` and ``true`` together, as in the evaluation code of Li et
        al. for the CMU benchmark (its truth windows include the 50 seed
        frames). By default the columns are chosen from ``true`` alone, as in
        the code of Martinez et al. for Human3.6M.

    Returns
    -------
    error : ndarray of shape (n_frames,) or (n_windows, n_frames)
        The error of each predicted frame, in radians.

    Raises
    ------
    ValueError
        If the shapes differ or are not 2D or 3D, if the number of columns is
        not a multiple of 3 above 6, or if a value is NaN or infinite.

    See Also
    --------
    expmap_frames_to_euler : The conversion to Euler angles.
    rotation_angle_error : The angles of the rotations between prediction and truth.
    skgru.datasets.load_cmu_motion_prediction : The CMU benchmark's windows.

    Notes
    -----
    The columns are chosen per window, from that window's truth: a column
    that is constant in the window does not count even if the prediction moves
    it. With a single true frame (and no ``observed``) no column moves and the
    error is 0. Angles are compared as numbers, not modulo 2 pi, as the papers
    do.

    Examples
    --------
    Two frames of the root and one joint; the joint turns about x in truth,
    and the prediction stays where it started:

    >>> import numpy as np
    >>> from skgru.mocap import euler_angle_error
    >>> true = np.zeros((2, 9))
    >>> true[:, 6] = [0.1, 0.3]
    >>> predicted = np.zeros((2, 9))
    >>> predicted[:, 6] = 0.1
    >>> predicted[:, 0:6] = 5.0  # the root never counts
    >>> np.round(euler_angle_error(predicted, true), 12)
    array([0. , 0.2])
    """
    predicted, true = _check_pair(predicted, true)
    pred_euler = expmap_frames_to_euler(predicted)
    true_euler = expmap_frames_to_euler(true)
    pred_euler[..., :_ROOT_COLUMNS] = 0.0
    true_euler[..., :_ROOT_COLUMNS] = 0.0

    reference = true_euler
    if observed is not None:
        observed = _check_observed(observed, true)
        seen = expmap_frames_to_euler(observed)
        seen[..., :_ROOT_COLUMNS] = 0.0
        reference = np.concatenate([seen, true_euler], axis=-2)
    moving = np.std(reference, axis=-2, keepdims=True) > _MOVING_STD
    difference = np.where(moving, pred_euler - true_euler, 0.0)
    return np.sqrt(np.sum(difference * difference, axis=-1))


@validate_params(
    {"predicted": ["array-like"], "true": ["array-like"], "observed": ["array-like", None]},
    prefer_skip_nested_validation=True,
)
def rotation_angle_error(predicted, true, *, observed=None):
    """Euclidean norm over the joints of the angle between predicted and true rotations.

    For every rotation triplet but the root's, the error of a joint is the
    angle of the rotation that takes the predicted rotation to the true one
    (the geodesic distance between them, in ``[0, pi]``). It is the same
    whichever way the rotations are written, so unlike
    :func:`euler_angle_error` it does not grow near gimbal lock. The root's
    position and rotation (columns 0 to 5) do not count, and of the other
    joints only those whose truth moves in the window (a column of the triplet
    with standard deviation over its frames above 1e-4), as in
    :func:`euler_angle_error`.

    Parameters
    ----------
    predicted : array-like of shape (n_frames, n_columns) or (n_windows, n_frames, n_columns)
        Predicted frames: raw exponential maps in radians (not z-scored), the
        first triplet the root position; ``n_columns`` a multiple of 3 and
        above 6 (117 for the CMU benchmark).
    true : array-like of the same shape as ``predicted``
        The true frames.
    observed : array-like of shape (n_seed, n_columns) or (n_windows, n_seed, n_columns), \
            default=None
        True frames seen before the predicted ones (the seed), used only to
        choose the joints: when given, a joint counts if it moves over
        ``observed`` and ``true`` together.

    Returns
    -------
    error : ndarray of shape (n_frames,) or (n_windows, n_frames)
        The error of each predicted frame, in radians.

    Raises
    ------
    ValueError
        If the shapes differ or are not 2D or 3D, if the number of columns is
        not a multiple of 3 above 6, or if a value is NaN or infinite.

    See Also
    --------
    euler_angle_error : The distance in Euler angles that the papers report.

    Notes
    -----
    With unit quaternions ``p`` and ``q`` of the two rotations, the angle is
    ``2 * arctan2(|v|, |w|)`` for ``(w, v)`` the product of ``p``'s conjugate
    and ``q``, which is accurate for small angles too. For rotations about
    one axis it is the difference of their angles (modulo a full turn).

    Examples
    --------
    One joint, turning about y (the middle Euler angle) in truth. The
    prediction of the second frame turns 0.05 radians further, past a quarter
    turn, where the Euler angles jump to their other branch: the rotations
    differ by 0.05 radians, their Euler angles by ``sqrt(2) * pi`` and more.

    >>> import numpy as np
    >>> from skgru.mocap import euler_angle_error, rotation_angle_error
    >>> true = np.zeros((2, 9))
    >>> true[0, 6:9] = [0.1, 1.4, 0.1]
    >>> true[1, 7] = 1.55
    >>> predicted = true.copy()
    >>> predicted[1, 7] = 1.6
    >>> np.round(rotation_angle_error(predicted, true), 12)
    array([0.  , 0.05])
    >>> np.round(euler_angle_error(predicted, true), 3)
    array([0.   , 4.443])
    """
    predicted, true = _check_pair(predicted, true)
    reference = true
    if observed is not None:
        reference = np.concatenate([_check_observed(observed, true), true], axis=-2)
    joints = slice(_ROOT_COLUMNS, None)
    moving = np.std(reference[..., joints], axis=-2, keepdims=True) > _MOVING_STD
    shape = true.shape[:-1] + (-1, 3)
    moving_joint = moving.reshape(moving.shape[:-1] + (-1, 3)).any(axis=-1)
    p = expmap_to_quaternion(predicted[..., joints].reshape(shape))
    q = expmap_to_quaternion(true[..., joints].reshape(shape))
    # The product conj(p) * q: its scalar part and the norm of its vector part.
    w = np.sum(p * q, axis=-1)
    v = p[..., :1] * q[..., 1:] - q[..., :1] * p[..., 1:] - np.cross(p[..., 1:], q[..., 1:])
    angle = 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))
    angle = np.where(moving_joint, angle, 0.0)
    return np.sqrt(np.sum(angle * angle, axis=-1))
