"""The BVH writer, apart from the reader so that :class:`~skgru.mocap.Motion` can use it.

:meth:`Motion.write <skgru.mocap.Motion.write>` writes BVH, and the reader in
:mod:`skgru.mocap.bvh` returns a :class:`~skgru.mocap.Motion`; keeping the
writer here, where it needs only a skeleton and channels, lets ``motion``
import it at the top without importing the reader. The public name is
:func:`skgru.mocap.write_bvh` (also ``skgru.mocap.bvh.write_bvh``); the axis
convention, shared with the reader, is described in :mod:`skgru.mocap.bvh`.
"""

import os
import re
from numbers import Integral, Real

import numpy as np
from sklearn.utils._param_validation import Interval, StrOptions, validate_params

from .._replacing import replacing
from ._root import ground_invariant_to_absolute
from ._rotations import EULER_ORDERS, expmap_to_matrix, matrix_to_euler
from .kinematics import check_channels
from .skeleton import Skeleton

__all__ = ["write_bvh"]

# Either case is accepted; StrOptions matches exactly, so both are listed.
_UP_AXES = StrOptions({"y", "z", "Y", "Z"})

# Q maps package coordinates to file coordinates for each supported up axis.
_AXES_TO_FILE = {
    "z": np.eye(3),
    "y": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}


def _axes(up_axis):
    key = up_axis.lower()
    return key, _AXES_TO_FILE[key]


def _depth_first(skeleton):
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(skeleton.children(j)))
    return order


def _orders_per_joint(order, n_joints):
    if isinstance(order, str):
        orders = [order] * n_joints
    else:
        orders = list(order)
        if len(orders) != n_joints:
            raise ValueError(
                f"order must be one string or {n_joints} strings (one per joint), got {len(orders)}"
            )
    result = []
    for o in orders:
        if not isinstance(o, str) or o.upper() not in EULER_ORDERS:
            raise ValueError(f"each order must be one of {EULER_ORDERS}, got {o!r}")
        result.append(o.upper())
    return result


@validate_params(
    {
        "path": [str, os.PathLike],
        "skeleton": [Skeleton],
        "channels": ["array-like"],
        "frame_rate": [Interval(Real, 0, None, closed="neither")],
        "ground_invariant": ["boolean"],
        "order": [str, list, tuple],
        "up_axis": [_UP_AXES],
        "initial_heading": [Interval(Real, None, None, closed="neither")],
        "initial_position": ["array-like"],
        "end_sites": [dict, None],
        "decimals": [Interval(Integral, 0, 17, closed="both")],
    },
    prefer_skip_nested_validation=True,
)
def write_bvh(
    path,
    skeleton,
    channels,
    frame_rate,
    *,
    ground_invariant,
    order="ZXY",
    up_axis="y",
    initial_heading=0.0,
    initial_position=(0.0, 0.0),
    end_sites=None,
    decimals=9,
):
    """Write motion in the package layout as a BVH file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file. A file already there is replaced once the new one
        is written whole.
    skeleton : Skeleton
        Joint names (no whitespace) and tree.
    channels : array-like of shape (n_frames, 6 * n_joints)
        Motion in the package layout.
    frame_rate : float
        Frames per second (the file stores ``Frame Time: 1 / frame_rate``).
    ground_invariant : bool
        Whether columns 0..5 are the ground-invariant root
        ``[phi, theta, dpsi, u, v, z]`` (as in the MIT file), integrated here
        from ``initial_heading`` and ``initial_position``, or an absolute
        exponential map and position (as :func:`read_bvh` returns). Required:
        guessing wrong would write a different motion.
    order : str or sequence of str, default="ZXY"
        Euler order of the rotation channels, one for all joints or one per
        joint (any of the six Tait-Bryan orders).
    up_axis : {"y", "z"}, default="y"
        The file's vertical axis. With ``"y"`` the package's ``(x, y, z)`` is
        written as the file's ``(y, z, x)``, as :func:`read_bvh` reads it back
        (see :mod:`skgru.mocap.bvh`); with ``"z"`` the axes are kept.
    initial_heading : float, default=0.0
        Heading of the first frame (radians), when ``ground_invariant``.
    initial_position : tuple of 2 floats, default=(0.0, 0.0)
        Floor position of the first frame, when ``ground_invariant``.
    end_sites : dict of int to array-like of shape (3,), default=None
        ``End Site`` offsets (package frame) of leaf joints; a leaf without
        one gets a zero offset.
    decimals : int, default=9
        Digits after the decimal point for angles (degrees) and positions,
        0 to 17.

    Raises
    ------
    ValueError
        If the channels do not fit the skeleton, or are too large to give
        finite angles and positions; no file is written then.

    Notes
    -----
    Every joint is written with three rotation channels, so rotations of leaf
    joints (which move no joint) are kept; leaves close with an End Site. The
    root has position channels; a non-root joint gets position channels only
    if its offset columns change over time, and its OFFSET is its first
    frame's offset.

    A BVH file nests each joint inside its parent, so it lists the joints
    depth first (each joint's descendants before its next sibling). A
    skeleton in another parents-first order (such as SMPL's, whose two hips
    come before the first knee) is written depth first, and :func:`read_bvh`
    gives it back in that order: the same motion, its joints (and their
    columns) reordered.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from skgru.mocap import Skeleton, read_bvh, write_bvh
    >>> skel = Skeleton(["hips", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]])
    >>> frames = skel.rest_channels(2)
    >>> frames[:, 5] = 900.0
    >>> frames[1, 6] = 0.5            # bend the knee about x in frame 1
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "walk.bvh")
    ...     write_bvh(path, skel, frames, 30.0, ground_invariant=False)
    ...     back = read_bvh(path)
    >>> bool(np.allclose(back.channels, frames))
    True
    """
    arr = check_channels(skeleton, channels)
    frame_rate, end_sites = _check_write_options(skeleton, frame_rate, end_sites)
    _, Q = _axes(up_axis)
    n_joints = skeleton.n_joints
    orders = _orders_per_joint(order, n_joints)
    if ground_invariant:
        # Refused below, as a whole, where the integrated path overflows.
        with np.errstate(over="ignore", invalid="ignore"):
            arr = ground_invariant_to_absolute(
                arr, initial_heading=initial_heading, initial_position=initial_position
            )
    n_frames = arr.shape[0]
    per_joint = arr.reshape(n_frames, n_joints, 6)
    moving = [
        j == 0 or bool(np.any(per_joint[:, j, 3:6] != per_joint[0, j, 3:6]))
        for j in range(n_joints)
    ]
    columns = []
    # Refused below, as a whole, where the values overflow.
    with np.errstate(over="ignore", invalid="ignore"):
        for j in _depth_first(skeleton):
            if moving[j]:
                columns.append(per_joint[:, j, 3:6] @ Q.T)
            R_file = Q @ expmap_to_matrix(per_joint[:, j, 0:3]) @ Q.T
            columns.append(matrix_to_euler(R_file, orders[j], degrees=True))
    values = np.concatenate(columns, axis=1) if columns else np.empty((n_frames, 0))
    # Finite channels can still be too large to turn into angles and
    # positions (rotations near the float limit), and a file of nan reads
    # back as no motion.
    if not np.all(np.isfinite(values)):
        frame = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
        raise ValueError(
            f"channels of frame {frame} are too large to write as BVH angles and "
            "positions (they give values that are not finite)"
        )

    fmt = f"{{:.{int(decimals)}f}}"
    out = ["HIERARCHY"]
    file_offsets = per_joint[0, :, 3:6] @ Q.T
    _emit_joint(out, skeleton, 0, 0, file_offsets, orders, moving, end_sites, Q, fmt)
    out.append("MOTION")
    out.append(f"Frames: {n_frames}")
    out.append(f"Frame Time: {1.0 / frame_rate:.15g}")
    row_fmt = " ".join([f"%.{int(decimals)}f"] * values.shape[1])
    out.extend(row_fmt % tuple(row) for row in values)
    with replacing(path) as partial, open(partial, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(out) + "\n")


def _check_write_options(skeleton, frame_rate, end_sites):
    """The frame rate as a float and the End Sites as a dict, checked against ``skeleton``."""
    # The reader joins the words of a name with single spaces, so only such
    # names come back unchanged.
    bad_names = [n for n in skeleton.names if not re.fullmatch(r"[^\s{}]+( [^\s{}]+)*", n)]
    if bad_names:
        raise ValueError(
            "BVH joint names must be words separated by single spaces, without braces; "
            f"these are not: {bad_names}"
        )
    frame_rate = float(frame_rate)
    if not np.isfinite(frame_rate):
        raise ValueError(f"frame_rate must be finite, got {frame_rate}")
    end_sites = {} if end_sites is None else dict(end_sites)
    for key, offset in end_sites.items():
        if key not in skeleton.leaves:
            raise ValueError(f"end_sites has joint {key!r}, which is not a leaf of the skeleton")
        try:
            offset = np.asarray(offset, dtype=np.float64)
        except (TypeError, ValueError):
            offset = None
        if offset is None or offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(
                f"end_sites[{key!r}] must be 3 finite numbers (an offset x, y, z), "
                f"got {end_sites[key]!r}"
            )
        end_sites[key] = offset
    return frame_rate, end_sites


def _emit_joint(out, skeleton, j, depth, file_offsets, orders, moving, end_sites, Q, fmt):
    """Append joint ``j``'s HIERARCHY lines, and its descendants', to ``out``."""
    pad = "  " * depth
    keyword = "ROOT" if j == 0 else "JOINT"
    out.append(f"{pad}{keyword} {skeleton.names[j]}")
    out.append(f"{pad}{{")
    offset = np.zeros(3) if j == 0 else file_offsets[j]
    out.append(f"{pad}  OFFSET " + " ".join(fmt.format(x) for x in offset))
    names = [f"{a}rotation" for a in orders[j]]
    if moving[j]:
        names = ["Xposition", "Yposition", "Zposition"] + names
    out.append(f"{pad}  CHANNELS {len(names)} " + " ".join(names))
    kids = skeleton.children(j)
    for child in kids:
        _emit_joint(
            out, skeleton, child, depth + 1, file_offsets, orders, moving, end_sites, Q, fmt
        )
    if not kids:
        tip = np.asarray(end_sites.get(j, np.zeros(3)), dtype=np.float64).reshape(3) @ Q.T
        out.append(f"{pad}  End Site")
        out.append(f"{pad}  {{")
        out.append(f"{pad}    OFFSET " + " ".join(fmt.format(x) for x in tip))
        out.append(f"{pad}  }}")
    out.append(f"{pad}}}")
