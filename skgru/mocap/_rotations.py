"""Rotation conversions: exponential maps, rotation matrices and Euler angles.

All functions act on column vectors (``v' = R @ v``) and are vectorised over
any number of leading axes. Exponential maps are axis-angle vectors ``r`` whose
direction is the rotation axis and whose norm is the angle in radians.

Euler angles follow the BVH meaning: an order such as ``"ZXY"`` names
*intrinsic* rotations applied in that order, so the matrix is
``R = R_z(a) @ R_x(b) @ R_y(c)`` for the angles ``(a, b, c)``.
"""

import numpy as np

__all__ = [
    "EULER_ORDERS",
    "expmap_to_matrix",
    "matrix_to_expmap",
    "euler_to_matrix",
    "matrix_to_euler",
    "axis_rotation",
]

#: The six Tait-Bryan orders (three distinct axes), as BVH spells them.
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}

# Below this angle the series expansions of sin(t)/t and friends are used:
# their truncation error at 1e-4 is far below double precision.
_SMALL_ANGLE = 1e-4


def _as_float_array(x, name, last_shape):
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < len(last_shape) or arr.shape[-len(last_shape) :] != last_shape:
        raise ValueError(f"{name} must have trailing shape {last_shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def _skew(v):
    """Cross-product matrices ``[v]_x`` for vectors on the last axis."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        [
            np.stack([zero, -z, y], axis=-1),
            np.stack([z, zero, -x], axis=-1),
            np.stack([-y, x, zero], axis=-1),
        ],
        axis=-2,
    )


def expmap_to_matrix(r):
    """Convert exponential maps to rotation matrices (Rodrigues' formula).

    Parameters
    ----------
    r : array-like of shape (..., 3)
        Axis-angle vectors; the norm is the angle in radians.

    Returns
    -------
    R : ndarray of shape (..., 3, 3)
        Rotation matrices acting on column vectors.

    Notes
    -----
    ``R = I + a K + b K^2`` with ``K = [r]_x``, ``a = sin(t)/t`` and
    ``b = (1 - cos(t))/t^2`` for ``t = |r|``; both coefficients switch to
    their Taylor series near ``t = 0`` so a zero vector gives the identity
    without dividing by zero.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import expmap_to_matrix
    >>> R = expmap_to_matrix([0.0, 0.0, np.pi / 2])
    >>> np.round(R @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    r = _as_float_array(r, "r", (3,))
    theta = _norm(r)
    small = theta < _SMALL_ANGLE
    theta2 = np.where(small, theta, 0.0) ** 2
    safe = np.where(small, 1.0, theta)
    # Away from 0 the formula is written for the unit axis K / t, whose
    # square cannot overflow where the angle is large.
    a = np.where(small, 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0, np.sin(safe))
    b = np.where(small, 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0, 1.0 - np.cos(safe))
    K = _skew(r / safe[..., None])
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def _norm(v):
    """Euclidean norms over the last axis, without overflow for large entries."""
    largest = np.max(np.abs(v), axis=-1)
    scale = np.where(largest > 0, largest, 1.0)
    return scale * np.sqrt(np.sum((v / scale[..., None]) ** 2, axis=-1))


def _matrix_to_quaternion(R):
    """Unit quaternions ``(w, x, y, z)`` with ``w >= 0`` (Shepperd's method).

    Each branch divides by the largest of the four candidate magnitudes, so the
    result keeps full precision for every rotation, including angles near pi
    where the trace-based formula breaks down.
    """
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = m00 + m11 + m22
    candidates = np.stack([trace, m00, m11, m22], axis=-1)
    choice = np.argmax(candidates, axis=-1)

    q = np.empty(R.shape[:-2] + (4,), dtype=np.float64)
    # w largest
    s = np.sqrt(np.maximum(1.0 + trace, 1e-300)) * 2.0
    qw = np.stack(
        [
            0.25 * s,
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 1, 0] - R[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 1e-300)) * 2.0
    qx = np.stack(
        [
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            0.25 * s,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 1e-300)) * 2.0
    qy = np.stack(
        [
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            0.25 * s,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 1e-300)) * 2.0
    qz = np.stack(
        [
            (R[..., 1, 0] - R[..., 0, 1]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
            0.25 * s,
        ],
        axis=-1,
    )
    for k, branch in enumerate((qw, qx, qy, qz)):
        mask = choice == k
        q[mask] = branch[mask]
    q *= np.where(q[..., :1] < 0.0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q


def matrix_to_expmap(R):
    """Convert rotation matrices to exponential maps.

    Parameters
    ----------
    R : array-like of shape (..., 3, 3)
        Rotation matrices (orthonormal, determinant +1).

    Returns
    -------
    r : ndarray of shape (..., 3)
        Axis-angle vectors with angle ``|r|`` in ``[0, pi]``.

    Notes
    -----
    The matrix goes through a unit quaternion computed with Shepperd's method,
    then ``r = 2 atan2(|v|, w) v / |v|``. This stays accurate near angle 0
    (where ``2 / w`` is the limit of the scale factor) and near pi (where the
    axis comes from the diagonal rather than the vanishing antisymmetric
    part). At exactly pi, ``r`` and ``-r`` are the same rotation; either may be
    returned.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import expmap_to_matrix, matrix_to_expmap
    >>> r = np.array([0.3, -0.2, 0.1])
    >>> np.allclose(matrix_to_expmap(expmap_to_matrix(r)), r)
    True
    """
    R = _as_float_array(R, "R", (3, 3))
    return quaternion_to_expmap(_matrix_to_quaternion(R))


def quaternion_to_expmap(q):
    """Exponential maps of unit quaternions ``(w, x, y, z)``, angles in ``[0, pi]``."""
    q = np.where(q[..., :1] < 0.0, -q, q)  # q and -q are one rotation; w >= 0 gives angle <= pi
    w = q[..., 0]
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    small = n < 1e-8
    # For tiny |v|, angle = 2 atan(n / w) ~ 2 n / w, so the scale is 2 / w
    # (w is close to 1 there, never near 0).
    scale = np.where(
        small, 2.0 / np.where(small, w, 1.0), 2.0 * np.arctan2(n, w) / np.where(small, 1.0, n)
    )
    return v * scale[..., None]


def expmap_to_quaternion(r):
    """Unit quaternions ``(w, x, y, z)`` of exponential maps (shape (..., 3))."""
    r = _as_float_array(r, "r", (3,))
    theta = _norm(r)
    small = theta < _SMALL_ANGLE
    theta2 = np.where(small, theta, 0.0) ** 2
    safe = np.where(small, 1.0, theta)
    # sin(t/2)/t by its series near 0; away from 0, sin(t/2) times the unit axis.
    half_sinc = np.where(small, 0.5 - theta2 / 48.0, np.sin(0.5 * safe))
    axis = r / safe[..., None]
    return np.concatenate([np.cos(0.5 * theta)[..., None], half_sinc[..., None] * axis], axis=-1)


def slerp(q0, q1, fraction):
    """Spherical interpolation from unit quaternions ``q0`` to ``q1``.

    ``fraction`` (shape ``q0.shape[:-1]``, or broadcastable to it) is 0 at
    ``q0`` and 1 at ``q1``; the path is the shorter of the two arcs, at
    constant angular speed.
    """
    fraction = np.asarray(fraction, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)  # the shorter way round
    dot = np.abs(dot)
    angle = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_angle = np.sin(angle)
    # Nearly equal rotations: the linear blend is exact to rounding there.
    close = sin_angle < 1e-9
    safe = np.where(close, 1.0, sin_angle)
    w0 = np.where(close, 1.0 - fraction, np.sin((1.0 - fraction) * angle) / safe)
    w1 = np.where(close, fraction, np.sin(fraction * angle) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def axis_rotation(axis, angle):
    """Rotation matrices about a coordinate axis.

    Parameters
    ----------
    axis : {"X", "Y", "Z"} or {0, 1, 2}
        The coordinate axis.
    angle : array-like of shape (...)
        Angles in radians (counter-clockwise seen from the positive axis).

    Returns
    -------
    R : ndarray of shape (..., 3, 3)
    """
    k = _AXIS_INDEX[axis.upper()] if isinstance(axis, str) else int(axis)
    if k not in (0, 1, 2):
        raise ValueError(f"axis must be 'X', 'Y', 'Z' or 0, 1, 2; got {axis!r}")
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    i, j = (k + 1) % 3, (k + 2) % 3
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., j, i] = s
    R[..., i, j] = -s
    return R


def _check_order(order):
    if not isinstance(order, str) or order.upper() not in EULER_ORDERS:
        raise ValueError(
            f"order must be one of the Tait-Bryan orders {EULER_ORDERS}, got {order!r}"
        )
    return order.upper()


def euler_to_matrix(angles, order="ZXY", *, degrees=False):
    """Convert intrinsic Tait-Bryan angles to rotation matrices.

    Parameters
    ----------
    angles : array-like of shape (..., 3)
        The three angles, in the order of the axes named by ``order``.
    order : str, default="ZXY"
        One of ``"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"``. ``"ZXY"`` means
        ``R = R_z(angles[..., 0]) @ R_x(angles[..., 1]) @ R_y(angles[..., 2])``,
        as a BVH ``CHANNELS ... Zrotation Xrotation Yrotation`` line does.
    degrees : bool, default=False
        Whether the angles are in degrees (as in BVH files).

    Returns
    -------
    R : ndarray of shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import euler_to_matrix
    >>> R = euler_to_matrix([90.0, 0.0, 0.0], "ZXY", degrees=True)
    >>> np.round(R @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    order = _check_order(order)
    angles = _as_float_array(angles, "angles", (3,))
    if degrees:
        angles = np.deg2rad(angles)
    R = axis_rotation(order[0], angles[..., 0])
    R = R @ axis_rotation(order[1], angles[..., 1])
    return R @ axis_rotation(order[2], angles[..., 2])


def matrix_to_euler(R, order="ZXY", *, degrees=False):
    """Convert rotation matrices to intrinsic Tait-Bryan angles.

    Parameters
    ----------
    R : array-like of shape (..., 3, 3)
        Rotation matrices.
    order : str, default="ZXY"
        See :func:`euler_to_matrix`.
    degrees : bool, default=False
        Return degrees instead of radians.

    Returns
    -------
    angles : ndarray of shape (..., 3)
        The first and last angles lie in ``[-pi, pi]``, the middle one in
        ``[-pi/2, pi/2]``. At gimbal lock (middle angle at +-pi/2) the first
        angle is set to 0 and the last one carries the whole remaining turn.

    Notes
    -----
    The middle angle is taken with ``atan2`` against ``cos`` recovered as a
    hypotenuse, which keeps it accurate close to +-pi/2. The last angle is then
    read off the residual rotation ``(R_i(a) R_j(b))^T R``, so the three angles
    rebuild ``R`` to rounding error, and within about 1e-11 where the middle
    angle is within 1e-12 of +-pi/2 (there the first angle is set to 0).

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import euler_to_matrix, matrix_to_euler
    >>> a = np.array([10.0, -20.0, 30.0])
    >>> rotation = euler_to_matrix(a, "XYZ", degrees=True)
    >>> np.allclose(matrix_to_euler(rotation, "XYZ", degrees=True), a)
    True
    """
    order = _check_order(order)
    R = _as_float_array(R, "R", (3, 3))
    i, j, k = (_AXIS_INDEX[c] for c in order)
    # +1 for the cyclic orders XYZ, YZX, ZXY; -1 for the others.
    sign = 1.0 if (j - i) % 3 == 1 else -1.0

    cos_b = np.hypot(R[..., i, i], R[..., i, j])
    b = np.arctan2(sign * R[..., i, k], cos_b)
    locked = cos_b < 1e-12
    a = np.arctan2(-sign * R[..., j, k], R[..., k, k])
    a = np.where(locked, 0.0, a)

    partial = axis_rotation(order[0], a) @ axis_rotation(order[1], b)
    residual = np.swapaxes(partial, -1, -2) @ R
    k1, k2 = (k + 1) % 3, (k + 2) % 3
    c = np.arctan2(residual[..., k2, k1], residual[..., k1, k1])

    angles = np.stack([a, b, c], axis=-1)
    return np.rad2deg(angles) if degrees else angles
