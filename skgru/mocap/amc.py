"""Reading Acclaim motion files (AMC) of a skeleton read from an ASF file.

An AMC file holds frames: a line with the frame number, then one line per
bone, its name and its values in the order of the bone's ``dof`` (the root's
``order``). ``:FULLY-SPECIFIED`` says every frame lists every bone that has
dofs; ``:DEGREES`` or ``:RADIANS`` gives the angle unit (default: the ASF
file's ``:units angle``). How bones and their values become the package's
joints and channels is described in the notes of :func:`~skgru.mocap.read_asf`.
"""

import os
import re
from numbers import Real

import numpy as np
from sklearn.utils._param_validation import Interval, validate_params

from ._rotations import matrix_to_expmap
from ._textfile import LineError, located, read_lines
from .asf import AcclaimSkeleton, fixed_axis_rotation
from .motion import Motion

__all__ = ["read_amc"]

#: The CMU database records at 120 frames per second; AMC files do not say.
CMU_FRAME_RATE = 120.0

_FRAME_NUMBER = re.compile(r"[+-]?[0-9]+")


def _header(content):
    """``(fully specified, angle unit or None, index of the first frame line)``."""
    fully, angle = False, None
    for k, (number, text) in enumerate(content):
        if not text.startswith(":"):
            return fully, angle, k
        key = text.split()[0].upper()
        if key == ":FULLY-SPECIFIED":
            fully = True
        elif key in (":DEGREES", ":RADIANS"):
            if angle is not None:
                raise located(number, "the angle unit is given twice")
            angle = "deg" if key == ":DEGREES" else "rad"
        else:
            raise located(
                number,
                f"unknown header {text.split()[0]!r} (expected :FULLY-SPECIFIED, "
                ":DEGREES or :RADIANS)",
            )
    return fully, angle, len(content)


def _frames(content, first, widths, fully):
    """Group the lines after the header into frames of ``{bone: values}``.

    Returns the frames and, for each, the line of its number.
    """
    frames, frame_lines, current, last_number = [], [], None, None
    for number, text in content[first:]:
        words = text.split()
        if len(words) == 1 and _FRAME_NUMBER.fullmatch(words[0]):
            value = int(words[0])
            if last_number is not None and value != last_number + 1:
                raise located(
                    number, f"frame number {value} is out of sequence (expected {last_number + 1})"
                )
            if current is not None:
                _check_complete(current, frame_lines[-1], last_number, widths, fully, None)
            last_number, current = value, {}
            frames.append(current)
            frame_lines.append(number)
            continue
        if current is None:
            raise located(number, f"expected a frame number before {text!r}")
        _bone_values(current, words, number, widths)
    if current is None:
        raise located(content[-1][0] if content else 1, "the file has no frames")
    _check_complete(current, frame_lines[-1], last_number, widths, fully, content[-1][0])
    return frames, frame_lines


def _bone_values(frame, words, number, widths):
    name = words[0]
    if name not in widths:
        raise located(number, f"bone {name!r} is not in the skeleton")
    if name in frame:
        raise located(number, f"bone {name!r} appears twice in one frame")
    if len(words) - 1 != widths[name]:
        raise located(
            number,
            f"bone {name!r} needs {widths[name]} value(s) (its dofs), found {len(words) - 1}",
        )
    try:
        values = [float(w) for w in words[1:]]
    except ValueError:
        bad = next(w for w in words[1:] if not _is_float(w))
        raise located(number, f"{bad!r} is not a number") from None
    if not np.all(np.isfinite(values)):
        raise located(number, "NaN or infinite value")
    frame[name] = values


def _is_float(word):
    try:
        float(word)
    except ValueError:
        return False
    return True


def _check_complete(frame, line, frame_number, widths, fully, last_line):
    """In a fully specified file, ``frame`` (numbered at ``line``) lists every bone.

    ``last_line`` is the file's last line when ``frame`` is the last frame.
    """
    if not fully:
        return
    missing = [name for name, width in widths.items() if width and name not in frame]
    if missing:
        where, why = (line, "") if last_line is None else (last_line, " (is the file cut short?)")
        raise located(
            where, f"frame {frame_number} lacks {missing} but the file is :FULLY-SPECIFIED{why}"
        )


def _value_table(frames, widths):
    """Per bone, an array (n_frames, width); a bone a frame leaves out keeps its last values."""
    table = {}
    for name, width in widths.items():
        values = np.zeros((len(frames), width))
        last = np.zeros(width)
        for t, frame in enumerate(frames):
            if name in frame:
                last = np.asarray(frame[name])
            values[t] = last
        table[name] = values
    return table


def _rotation(values, dofs, angle_scale, prefix="r"):
    """``M`` of each frame: the rotation dofs applied in their order (fixed axes)."""
    n_frames = values.shape[0]
    letters = "".join(d[1].upper() for d in dofs if d.lower().startswith(prefix))
    if not letters:
        return np.broadcast_to(np.eye(3), (n_frames, 3, 3))
    by_axis = {}
    for column, dof in enumerate(dofs):
        if dof.lower().startswith(prefix):
            by_axis[dof[1].upper()] = values[:, column] * angle_scale
    return fixed_axis_rotation(by_axis, letters)


def _translation(values, dofs, length_scale):
    """The translation dofs ``tx ty tz`` of each frame, (n_frames, 3)."""
    out = np.zeros((values.shape[0], 3))
    for column, dof in enumerate(dofs):
        if dof.lower() in ("tx", "ty", "tz"):
            out[:, "xyz".index(dof[1].lower())] = values[:, column] / length_scale
    return out


def _bone_vectors(skeleton, table):
    """Each bone's vector in every frame, (n_frames, 3) in file axes."""
    vectors = {}
    for name, bone in skeleton.acclaim_bones.items():
        values = table.get(name)
        vector = np.broadcast_to(bone.vector, (next(iter(table.values())).shape[0], 3)).copy()
        if values is not None and values.shape[1]:
            C = skeleton.axis_matrix(name)
            vector += _translation(values, bone.dofs, skeleton.length_multiplier) @ C.T
            if "l" in bone.dofs:
                stretch = values[:, bone.dofs.index("l")] / skeleton.length_multiplier
                vector += stretch[:, None] * bone.direction
        vectors[name] = vector
    return vectors


def _channels(skeleton, table, angle_scale):
    """The package channels of the motion, (n_frames, 6 * n_joints)."""
    Q = skeleton.axes_to_file
    n_frames = next(iter(table.values())).shape[0]
    per_joint = np.zeros((n_frames, skeleton.n_joints, 6))
    vectors = _bone_vectors(skeleton, table)

    root = skeleton.acclaim_root
    values = table["root"]
    order = tuple(d.lower() for d in root.order)
    C = skeleton.axis_matrix("root")
    local = C @ _rotation(values, order, angle_scale) @ C.T
    per_joint[:, 0, 0:3] = matrix_to_expmap(Q.T @ local @ Q)
    position = root.position + _translation(values, order, skeleton.length_multiplier)
    per_joint[:, 0, 3:6] = position @ Q

    for j in range(1, skeleton.n_joints):
        name = skeleton.joint_bones[j]
        parent_bone = skeleton.joint_bones[skeleton.parents[j]]
        if parent_bone != "root":
            # a joint sits at the end of its parent joint's bone
            per_joint[:, j, 3:6] = vectors[parent_bone] @ Q
        if name is None:
            continue
        bone = skeleton.acclaim_bones[name]
        C = skeleton.axis_matrix(name)
        rotation = _rotation(table[name], bone.dofs, angle_scale)
        per_joint[:, j, 0:3] = matrix_to_expmap(Q.T @ (C @ rotation @ C.T) @ Q)
    return per_joint.reshape(n_frames, -1)


def _channel_specs(skeleton):
    """BVH channel names per joint, from the dofs (the first named turns first)."""
    specs = []
    for name in skeleton.joint_bones:
        if name is None:
            specs.append(())
            continue
        if name == "root":
            dofs = [d.lower() for d in skeleton.acclaim_root.order]
            moves = ("Xposition", "Yposition", "Zposition")
        else:
            dofs = list(skeleton.acclaim_bones[name].dofs)
            moves = ()
        # fixed-axis order x-then-y-then-z is BVH's (intrinsic) Z Y X
        turns = [f"{d[1].upper()}rotation" for d in reversed(dofs) if d.startswith("r")]
        specs.append(moves + tuple(turns))
    return tuple(specs)


@validate_params(
    {
        "path": [str, os.PathLike],
        "skeleton": [AcclaimSkeleton],
        "frame_rate": [Interval(Real, 0, None, closed="neither")],
    },
    prefer_skip_nested_validation=True,
)
def read_amc(path, skeleton, *, frame_rate=CMU_FRAME_RATE):
    """Read an Acclaim motion file (AMC) into the package's channel layout.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.amc`` file.
    skeleton : AcclaimSkeleton
        Its skeleton, from :func:`~skgru.mocap.read_asf`.
    frame_rate : float, default=120.0
        Frames per second. AMC files do not store it; the CMU database
        records at 120.

    Returns
    -------
    motion : Motion
        The same type :func:`~skgru.mocap.read_bvh` returns: the skeleton,
        the channels (absolute root, z up, in the skeleton's units), the frame
        time and BVH channel names per joint, so that ``motion.positions()``
        (the root and the end of every bone), ``motion.write(path)`` and
        :class:`~skgru.preprocessing.MocapNormalizer` work as for BVH.

    Raises
    ------
    ValueError
        For a malformed file; the message names the file and the line (a
        wrong number of values for a bone, a bone the skeleton does not have,
        a frame number out of sequence, a frame that lacks bones in a
        ``:FULLY-SPECIFIED`` file or at the end of a file cut short, ...).

    See Also
    --------
    read_asf : Read the skeleton.

    Notes
    -----
    The values become channels as the notes of :func:`read_asf` describe.
    Frame numbers must follow each other (the first may be any number). In
    a file that is not ``:FULLY-SPECIFIED``, a bone that a frame leaves out
    keeps its values from the frame before (zero in the first frame).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from skgru.mocap import read_amc, read_asf
    >>> asf = '''
    ... :root
    ...   order TX TY TZ RX RY RZ
    ...   axis XYZ
    ... :bonedata
    ...   begin
    ...     name thigh
    ...     direction 0 -1 0
    ...     length 40
    ...     axis 0 0 0 XYZ
    ...     dof rx
    ...   end
    ... :hierarchy
    ...   begin
    ...     root thigh
    ...   end
    ... '''
    >>> amc = '''\\
    ... :FULLY-SPECIFIED
    ... :DEGREES
    ... 1
    ... root 0 90 0 0 0 0
    ... thigh 0
    ... 2
    ... root 0 90 0 0 0 0
    ... thigh -90
    ... '''
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     for name, text in (("leg.asf", asf), ("walk.amc", amc)):
    ...         with open(os.path.join(tmp, name), "w") as f:
    ...             _ = f.write(text)
    ...     skel = read_asf(os.path.join(tmp, "leg.asf"))
    ...     motion = read_amc(os.path.join(tmp, "walk.amc"), skel)
    >>> np.round(motion.positions()[:, -1], 6)   # the thigh's end, swung forward
    array([[ 0.,  0., 50.],
           [40.,  0., 90.]])
    """
    lines = read_lines(path, "an AMC file")
    try:
        channels = _read_amc_lines(lines, skeleton)
    except LineError as exc:
        raise exc.in_file(path) from None
    return Motion(
        skeleton=skeleton,
        channels=channels,
        frame_time=1.0 / float(frame_rate),
        channel_specs=_channel_specs(skeleton),
        end_sites={},
        up_axis=skeleton.up_axis,
    )


def _read_amc_lines(lines, skeleton):
    content = []
    for number, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if text:
            content.append((number, text))
    fully, angle, first = _header(content)
    angle = angle or skeleton.angle_unit
    widths = {"root": len(skeleton.acclaim_root.order)}
    widths.update({name: len(bone.dofs) for name, bone in skeleton.acclaim_bones.items()})
    frames, _ = _frames(content, first, widths, fully)
    table = _value_table(frames, widths)
    return _channels(skeleton, table, np.pi / 180.0 if angle == "deg" else 1.0)
