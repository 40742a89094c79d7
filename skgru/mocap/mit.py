"""Reading the MIT walking file, Graham Taylor's ``motion.mat``.

The file is a MATLAB file with a cell array ``Motion`` of sequences (one row
per frame, 108 channels: 18 joints x an exponential-map rotation and an
offset, the root ground-invariant) and a struct ``skel`` whose ``tree`` gives
the skeleton. This module only parses that layout;
:func:`skgru.datasets.load_mit_walking` adds the checksum, the description
and the download (:func:`skgru.datasets.fetch_mit_walking`).
"""

import os
import zlib

import numpy as np
from scipy.io import loadmat
from scipy.io.matlab import MatReadError
from sklearn.utils import Bunch

from .skeleton import Skeleton

__all__ = ["MIT_WALKING_URL", "read_mit_walking_file"]

#: Where Graham Taylor published the file with his NIPS 2006 code.
MIT_WALKING_URL = "http://www.uoguelph.ca/~gwtaylor/publications/nips2006mhmublv/motion.mat"

_N_CHANNELS = 108  # 18 joints x (3 rotation + 3 offset) columns
# The file does not store its frame rate: Taylor kept every fourth frame of
# the 120 fps recording.
_FRAME_RATE = 30.0

_ORIGIN = (
    "motion.mat is the file Graham Taylor published with his NIPS 2006 code "
    f"({MIT_WALKING_URL}); that address may no longer answer"
)


def _not_this_data(path, problem):
    return ValueError(
        f"{path} is not the MIT walking file: {problem}. Expected Taylor's motion.mat; {_ORIGIN}."
    )


def _read_sequences(path, contents):
    if "Motion" not in contents:
        found = sorted(k for k in contents if not k.startswith("__"))
        raise _not_this_data(path, f"it has no variable 'Motion' (found {found})")
    motion = contents["Motion"]
    if not isinstance(motion, np.ndarray) or motion.dtype != object or motion.size == 0:
        raise _not_this_data(
            path,
            "'Motion' must be a cell array of sequences, got "
            f"{type(motion).__name__} of shape {np.shape(motion)}",
        )
    sequences = []
    for i, seq in enumerate(motion.ravel()):
        if (
            not isinstance(seq, np.ndarray)
            or seq.dtype.kind not in "iuf"
            or seq.ndim != 2
            or seq.shape[1] != _N_CHANNELS
            or seq.shape[0] == 0
        ):
            dtype = getattr(seq, "dtype", type(seq).__name__)
            raise _not_this_data(
                path,
                f"'Motion' sequence {i} has shape {np.shape(seq)} and dtype {dtype}; "
                f"expected real frames of shape (n_frames, {_N_CHANNELS})",
            )
        seq = np.ascontiguousarray(seq, dtype=np.float64)
        if not np.all(np.isfinite(seq)):
            raise _not_this_data(path, f"'Motion' sequence {i} has NaN or infinite values")
        sequences.append(seq)
    return sequences


def _read_skeleton(path, contents, first_frames):
    if "skel" not in contents:
        found = sorted(k for k in contents if not k.startswith("__"))
        raise _not_this_data(path, f"it has no variable 'skel' (found {found})")
    skel = np.atleast_1d(contents["skel"]).ravel()
    if skel.size != 1 or not hasattr(skel[0], "tree"):
        raise _not_this_data(path, "'skel' must be a struct with a field 'tree'")
    kind = getattr(skel[0], "type", None)
    if kind is not None and np.size(kind) and str(np.ravel(kind)[0]).lower() != "mit":
        raise _not_this_data(path, f"'skel.type' is {np.ravel(kind)[0]!r}, not 'mit'")
    try:
        return Skeleton.from_mit_tree(skel[0].tree, channels=first_frames)
    except ValueError as exc:
        raise _not_this_data(path, f"its skeleton 'skel.tree' is unusable ({exc})") from exc


def read_mit_walking_file(path):
    """Read a MATLAB file in the layout of the MIT walking ``motion.mat``.

    Only the layout is checked, not that the file is exactly Taylor's: for
    the data set, with its checksum and description, use
    :func:`skgru.datasets.load_mit_walking`.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mat`` file.

    Returns
    -------
    walking : :class:`~sklearn.utils.Bunch`
        With the keys:

        data : list of ndarray of shape (n_frames_i, 108), dtype float64
            The sequences of the cell array ``Motion``, in the file's channel
            layout (the root ground-invariant; see
            :func:`~skgru.mocap.ground_invariant_to_absolute`).
        skeleton : :class:`~skgru.mocap.Skeleton`
            The 18-joint skeleton of ``skel.tree``, with the bone offsets of
            the first frame, in mm.
        channel_names : list of str
            The names of the 108 channels.
        frame_rate : float
            Frames per second, 30.0 (the file does not store it).

    Raises
    ------
    OSError
        If the file cannot be opened (:class:`FileNotFoundError` when there
        is none).
    ValueError
        If it is not a MATLAB file of this layout; the message names the
        file and what is wrong with it.

    See Also
    --------
    skgru.datasets.load_mit_walking : The data set, checked against Taylor's file.
    read_motion_file : The same file as three :class:`~skgru.mocap.Motion`.

    Examples
    --------
    A small file of the same layout (a chain of 18 joints, numbered from 1
    as in MATLAB), written with :func:`scipy.io.savemat`:

    >>> import os, tempfile
    >>> import numpy as np
    >>> from scipy.io import savemat
    >>> from skgru.mocap import read_mit_walking_file
    >>> fields = [("parent", object), ("children", object), ("or", object), ("offset", object)]
    >>> tree = np.zeros((1, 18), dtype=fields)
    >>> for j in range(18):
    ...     children = [j + 2] if j < 17 else []
    ...     tree[0, j] = (j, children, 6 * j + np.arange(1, 4), 6 * j + np.arange(4, 7))
    >>> frames = np.zeros((5, 108))
    >>> frames[:, 6 * np.arange(1, 18) + 5] = -100.0   # each bone 100 mm long
    >>> sequences = np.empty((1, 2), dtype=object)
    >>> sequences[0, 0], sequences[0, 1] = frames, frames[:3]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "motion.mat")
    ...     savemat(path, {"Motion": sequences, "skel": {"type": "mit", "tree": tree}})
    ...     walking = read_mit_walking_file(path)
    >>> [seq.shape for seq in walking.data], walking.frame_rate
    ([(5, 108), (3, 108)], 30.0)
    >>> walking.skeleton.n_joints, walking.skeleton.units
    (18, 'mm')
    """
    with open(os.fspath(path), "rb") as f:
        try:
            contents = loadmat(f, squeeze_me=False, struct_as_record=False)
        except (
            MatReadError,
            ValueError,
            TypeError,
            OSError,
            NotImplementedError,
            # A damaged file fails inside scipy's readers: its compressed
            # data (zlib.error) or a header too short for them (IndexError).
            zlib.error,
            IndexError,
            EOFError,
        ) as exc:
            raise _not_this_data(
                path, f"scipy.io.loadmat cannot read it as a MATLAB file ({exc})"
            ) from exc
    sequences = _read_sequences(path, contents)
    skeleton = _read_skeleton(path, contents, sequences[0])
    return Bunch(
        data=sequences,
        skeleton=skeleton,
        channel_names=list(skeleton.channel_names()),
        frame_rate=_FRAME_RATE,
    )
