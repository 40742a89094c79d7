"""Forward kinematics: joint positions from channels in the MIT layout."""

import numpy as np

from ._root import ground_invariant_to_absolute
from ._rotations import expmap_to_matrix
from .skeleton import Skeleton

__all__ = ["forward_kinematics", "check_channels"]


def check_channels(skeleton, channels, name="channels"):
    """Validate motion channels against a skeleton.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton the channels belong to: it sets the expected width (6
        columns per joint) and names the channel of the first bad value in
        an error.
    channels : array-like of shape (n_frames, 6 * n_joints)
        Frames in the MIT layout, as :func:`forward_kinematics` takes them:
        at least one frame, all values finite. Boolean and integer values
        are converted to float64.
    name : str, default="channels"
        Name used in error messages.

    Returns
    -------
    channels : ndarray of shape (n_frames, 6 * n_joints), float64

    Raises
    ------
    TypeError
        If ``skeleton`` is not a :class:`Skeleton` or the values are not numeric.
    ValueError
        If the shape does not match the skeleton or a value is NaN or infinite.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import Skeleton, check_channels
    >>> skel = Skeleton(["root", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]])
    >>> check_channels(skel, skel.rest_channels(2)).shape
    (2, 12)
    >>> check_channels(skel, np.zeros((2, 6)))
    Traceback (most recent call last):
    ...
    ValueError: channels must have shape (n_frames, 12) for a 2-joint skeleton ...
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
    arr = np.asarray(channels)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    width = skeleton.n_channels
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(
            f"{name} must have shape (n_frames, {width}) for a {skeleton.n_joints}-joint "
            f"skeleton (6 columns per joint), got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError(f"{name} has no frames")
    bad = ~np.isfinite(arr)
    if bad.any():
        frame, column = np.argwhere(bad)[0]
        raise ValueError(
            f"{name} contains {int(bad.sum())} NaN or infinite value(s); the first is at "
            f"frame {frame}, column {column} ({skeleton.channel_names()[column]})"
        )
    return arr


def forward_kinematics(
    skeleton,
    channels,
    *,
    ground_invariant=True,
    initial_heading=0.0,
    initial_position=(0.0, 0.0),
    offsets="channels",
):
    """Compute world positions of all joints.

    Parameters
    ----------
    skeleton : Skeleton
        The joint tree (parents) of the channels.
    channels : array-like of shape (n_frames, 6 * n_joints)
        Frames in the MIT layout: for joint ``j``, columns ``6j..6j+2`` are its
        exponential-map rotation relative to its parent and ``6j+3..6j+5`` its
        offset in the parent's frame. Columns 0..5 describe the root, either
        ground-invariantly (see ``ground_invariant``) or as an absolute
        exponential map and position.
    ground_invariant : bool, default=True
        Whether columns 0..5 are ``[phi, theta, dpsi, u, v, z]`` (as in the MIT
        file). They are then integrated with
        :func:`~skgru.mocap.ground_invariant_to_absolute`.
    initial_heading : float, default=0.0
        Heading of the first frame in radians, used when ``ground_invariant``.
    initial_position : tuple of 2 floats, default=(0.0, 0.0)
        Floor position of the root in the first frame, used when
        ``ground_invariant``.
    offsets : {"channels", "skeleton"}, default="channels"
        Where the bone offsets come from: the offset columns of each frame
        (which allows bones that change length, as BVH position channels do)
        or ``skeleton.offsets``.

    Returns
    -------
    positions : ndarray of shape (n_frames, n_joints, 3)
        Joint positions in the world frame, in the channels' units (mm for
        MIT), z up.

    Notes
    -----
    With ``G_0 = E(r_0)`` and ``p_0`` the root position, each child ``j`` of
    ``q`` gets ``p_j = p_q + G_q o_j`` and ``G_j = G_q E(r_j)``, where ``E`` is
    the exponential map. All frames are computed at once; only the joints are
    visited one by one.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import Skeleton, forward_kinematics
    >>> skel = Skeleton(["root", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]])
    >>> frame = skel.rest_channels(1)
    >>> frame[0, 0] = np.pi / 2       # root turned 90 degrees about x
    >>> frame[0, 5] = 1000.0          # root 1 m up
    >>> np.round(forward_kinematics(skel, frame, ground_invariant=False), 6)
    array([[[   0.,    0., 1000.],
            [   0.,  400., 1000.]]])
    """
    arr = check_channels(skeleton, channels)
    if offsets not in ("channels", "skeleton"):
        raise ValueError(f"offsets must be 'channels' or 'skeleton', got {offsets!r}")
    if ground_invariant:
        arr = ground_invariant_to_absolute(
            arr, initial_heading=initial_heading, initial_position=initial_position
        )

    n_frames, n_joints = arr.shape[0], skeleton.n_joints
    per_joint = arr.reshape(n_frames, n_joints, 6)
    local = expmap_to_matrix(per_joint[:, :, 0:3])
    if offsets == "channels":
        bone = per_joint[:, :, 3:6]
    else:
        bone = np.broadcast_to(skeleton.offsets, (n_frames, n_joints, 3))

    positions = np.empty((n_frames, n_joints, 3))
    world = np.empty((n_frames, n_joints, 3, 3))
    positions[:, 0] = per_joint[:, 0, 3:6]
    world[:, 0] = local[:, 0]
    for j in range(1, n_joints):
        q = skeleton.parents[j]
        positions[:, j] = positions[:, q] + np.einsum("tab,tb->ta", world[:, q], bone[:, j])
        world[:, j] = world[:, q] @ local[:, j]
    return positions
