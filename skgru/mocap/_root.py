"""Ground-invariant root transform of the MIT channel layout, and its inverse.

A motion-capture frame stores the root (pelvis) as an absolute orientation and
an absolute position. Where the person walks and which way they face are
arbitrary, so a sequence model should see neither. The ground-invariant form
keeps what is intrinsic to the gait:

* ``phi``, ``theta``: tilts of the body's forward and left axes, measured from
  straight down (both ``pi/2`` when upright);
* ``dpsi``: change of heading to the next frame (left turns positive);
* ``u``, ``v``: displacement on the floor to the next frame, forward and to the
  right, in the body's heading frame;
* ``z``: height of the root above the floor.

Channel layout: joint ``j`` occupies columns ``6j .. 6j+5`` (exponential-map
rotation, then offset); the root is joint 0, so columns 0..2 hold its
exponential map and 3..5 its position (x, y horizontal, z up).
"""

import numpy as np

from ._rotations import expmap_to_matrix, matrix_to_expmap

__all__ = ["absolute_to_ground_invariant", "ground_invariant_to_absolute"]

# How far above the horizontal (the cosine of its angle from straight up) the
# root's local z axis must point for a frame to come back from its
# ground-invariant form.
_UPRIGHT_MIN = 1e-2


def _check_channels(channels, name="channels", min_frames=1):
    arr = np.asarray(channels)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim != 2:
        raise ValueError(
            f"{name} must be a 2-D array of shape (n_frames, n_columns), got shape {arr.shape}"
        )
    if arr.shape[1] < 6:
        raise ValueError(
            f"{name} needs at least 6 columns (the root's rotation and position), "
            f"got {arr.shape[1]}"
        )
    if arr.shape[0] < min_frames:
        raise ValueError(f"{name} needs at least {min_frames} frame(s), got {arr.shape[0]}")
    if not np.all(np.isfinite(arr[:, :6])):
        rows = np.unique(np.nonzero(~np.isfinite(arr[:, :6]))[0])
        raise ValueError(f"{name} has NaN or infinite root values (first bad frame: {rows[0]})")
    return arr


def frames_not_upright(channels):
    """Which frames' roots the ground-invariant form cannot give back.

    The two tilts describe the root's forward and left axes by their angles
    from straight down, which a frame shares with its mirror image through
    the plane of its forward axis and the vertical; the inverse takes the
    one whose local z axis points up. A frame whose root's local z axis
    points down, or about level (a body upside down or lying face down, or
    a skeleton whose root frame has another axis up), comes back mirrored.

    Parameters
    ----------
    channels : ndarray of shape (n_frames, n_columns)
        Frames with an absolute root in columns 0..2.

    Returns
    -------
    mask : ndarray of shape (n_frames,), dtype bool
    """
    up_z = expmap_to_matrix(np.asarray(channels, dtype=np.float64)[:, :3])[:, 2, 2]
    return up_z < _UPRIGHT_MIN


def absolute_to_ground_invariant(channels):
    """Replace an absolute root by its ground-invariant description.

    Parameters
    ----------
    channels : array-like of shape (n_frames, n_columns)
        Frames in the MIT layout with ``n_columns >= 6`` and ``n_frames >= 2``.
        Columns 0..2 are the root's exponential map and 3..5 its absolute
        position ``(x, y, z)`` with z up.

    Returns
    -------
    out : ndarray of shape (n_frames, n_columns)
        A copy whose columns 0..5 are ``[phi, theta, dpsi, u, v, z]``; the other
        columns are unchanged. ``dpsi``, ``u`` and ``v`` describe the step from
        frame ``t`` to ``t + 1``; the last frame has no next frame, so it gets a
        copy of the values of frame ``T - 2``.

    See Also
    --------
    ground_invariant_to_absolute : The inverse.

    Notes
    -----
    The inverse gives a frame back only while the root's local z axis points
    up: the tilts do not tell a root frame from its mirror image through the
    vertical plane of its forward axis, and the inverse takes the one whose
    z axis points up. A body upside down or lying face down, or a skeleton
    whose root frame has another axis up, comes back mirrored;
    :class:`~skgru.preprocessing.MocapNormalizer` warns of such frames.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import absolute_to_ground_invariant
    >>> frames = np.zeros((3, 6))
    >>> frames[:, 3] = [0.0, 10.0, 20.0]  # walking 10 mm per frame along +x
    >>> frames[:, 5] = 900.0
    >>> absolute_to_ground_invariant(frames)[:, 2:6]
    array([[  0.,  10.,   0., 900.],
           [  0.,  10.,   0., 900.],
           [  0.,  10.,   0., 900.]])
    """
    arr = _check_channels(channels, min_frames=2)
    out = arr.copy()

    R = expmap_to_matrix(arr[:, 0:3])
    forward = R[:, :, 0]
    left = R[:, :, 1]

    phi = np.arccos(np.clip(-forward[:, 2], -1.0, 1.0))
    theta = np.arccos(np.clip(-left[:, 2], -1.0, 1.0))

    # Unwrapping keeps each heading change within (-pi, pi], so a walk that
    # crosses the atan2 branch cut does not produce a spurious full turn.
    psi = np.unwrap(np.arctan2(forward[:, 1], forward[:, 0]))
    dpsi = np.diff(psi)

    with np.errstate(over="ignore", invalid="ignore"):
        step = np.diff(arr[:, 3:5], axis=0)
        cos_psi, sin_psi = np.cos(psi[:-1]), np.sin(psi[:-1])
        u = step[:, 0] * cos_psi + step[:, 1] * sin_psi
        v = step[:, 0] * sin_psi - step[:, 1] * cos_psi
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
        frame = int(np.flatnonzero(~(np.isfinite(u) & np.isfinite(v)))[0])
        raise ValueError(
            f"channels has root positions too large for the step from frame {frame} to "
            f"{frame + 1} to be computed in float64"
        )

    out[:, 0] = phi
    out[:, 1] = theta
    out[:-1, 2] = dpsi
    out[:-1, 3] = u
    out[:-1, 4] = v
    out[-1, 2:5] = out[-2, 2:5]
    # column 5 (the height) is kept as it is
    return out


def ground_invariant_to_absolute(channels, initial_heading=0.0, initial_position=(0.0, 0.0)):
    """Integrate a ground-invariant root back to an absolute one.

    Parameters
    ----------
    channels : array-like of shape (n_frames, n_columns)
        Frames whose columns 0..5 are ``[phi, theta, dpsi, u, v, z]`` (the
        output of :func:`absolute_to_ground_invariant`, or the MIT file as it
        is stored).
    initial_heading : float, default=0.0
        Heading ``psi`` of the first frame, in radians (0 faces +x,
        counter-clockwise positive).
    initial_position : tuple of 2 floats, default=(0.0, 0.0)
        Floor position ``(x, y)`` of the root in the first frame.

    Returns
    -------
    out : ndarray of shape (n_frames, n_columns)
        A copy whose columns 0..2 are the root's exponential map and 3..5 its
        absolute position; the other columns are unchanged. The last frame's
        ``dpsi``, ``u``, ``v`` are not used (they would describe a step past
        the end).

    See Also
    --------
    absolute_to_ground_invariant : The forward transform.

    Notes
    -----
    The heading is ``psi_t = psi_0 + sum_{s<t} dpsi_s``, and the floor
    position advances by ``u`` along ``(cos psi, sin psi)`` and ``v`` along
    ``(sin psi, -cos psi)`` (to the right). The root frame ``[f, l, up]`` is
    rebuilt from the tilts: ``f`` makes angle ``phi`` with straight down in the
    heading's vertical plane, and ``l`` is the unit vector orthogonal to ``f``
    that makes angle ``theta`` with straight down, choosing the solution whose
    ``up = f x l`` points upward.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import ground_invariant_to_absolute
    >>> frames = np.zeros((3, 6))
    >>> frames[:, :2] = np.pi / 2       # upright
    >>> frames[:, 3] = 10.0             # 10 mm forward per frame
    >>> frames[:, 5] = 900.0
    >>> ground_invariant_to_absolute(frames)[:, 3:6]
    array([[  0.,   0., 900.],
           [ 10.,   0., 900.],
           [ 20.,   0., 900.]])
    """
    arr = _check_channels(channels)
    try:
        x0, y0 = (float(c) for c in initial_position)
    except (TypeError, ValueError):
        raise ValueError(
            f"initial_position must be a pair of numbers (x, y), got {initial_position!r}"
        ) from None
    psi0 = float(initial_heading)
    if not np.isfinite([x0, y0, psi0]).all():
        raise ValueError("initial_heading and initial_position must be finite")

    out = arr.copy()
    n = arr.shape[0]
    phi, theta, dpsi, u, v = (arr[:, c] for c in range(5))

    psi = psi0 + np.concatenate([[0.0], np.cumsum(dpsi[:-1])])
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    dx = u[:-1] * cos_psi[:-1] + v[:-1] * sin_psi[:-1]
    dy = u[:-1] * sin_psi[:-1] - v[:-1] * cos_psi[:-1]
    out[:, 3] = x0 + np.concatenate([[0.0], np.cumsum(dx)])
    out[:, 4] = y0 + np.concatenate([[0.0], np.cumsum(dy)])
    # column 5 (the height) is kept as it is

    zeros = np.zeros(n)
    ones = np.ones(n)
    heading = np.stack([cos_psi, sin_psi, zeros], axis=1)
    side = np.stack([-sin_psi, cos_psi, zeros], axis=1)
    e_z = np.stack([zeros, zeros, ones], axis=1)
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)
    # g completes (f, side) to an orthonormal basis: it is f turned up by 90
    # degrees in the heading's vertical plane.
    g = cos_phi[:, None] * heading + sin_phi[:, None] * e_z
    forward = sin_phi[:, None] * heading - cos_phi[:, None] * e_z

    # A forward axis pointing straight up or down leaves the heading undefined;
    # guard the division there (such a pose is not a walking pose anyway).
    safe_sin_phi = np.where(np.abs(sin_phi) < 1e-12, 1e-12, sin_phi)
    sin_a = np.clip(-np.cos(theta) / safe_sin_phi, -1.0, 1.0)
    cos_a = np.sqrt(1.0 - sin_a * sin_a)
    left = cos_a[:, None] * side + sin_a[:, None] * g
    up = np.cross(forward, left)

    R = np.stack([forward, left, up], axis=2)
    out[:, 0:3] = matrix_to_expmap(R)
    return out
