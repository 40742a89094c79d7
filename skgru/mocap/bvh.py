"""Reading and writing BVH (Biovision hierarchy) motion files.

Motion is exchanged in the package's own layout (see
:func:`~skgru.mocap.forward_kinematics`): 6 columns per joint, an
exponential-map rotation relative to the parent followed by the joint's offset
in the parent's frame; the root's offset columns hold its absolute position.
The package's world frame is z up, x forward, y to the left (right-handed).

Axis convention
---------------
BVH files are usually y up. With ``up_axis="y"`` (the default) a file's
``(x, y, z)`` is the package's ``(y, z, x)``: the file's y is up, its z is the
package's forward x and its x the package's left y. This is a proper rotation
(a cyclic permutation of the axes), so handedness and rotation signs survive,
and writing then reading with the same ``up_axis`` gives back the same motion
(with its joints depth first, as a file lists them; see :func:`write_bvh`).
With ``up_axis="z"`` the file's axes are taken as they are.

Position channels
-----------------
Where a joint has position channels, their values are its translation from the
parent (they replace the OFFSET components they name, as most animation tools
read them). Files written here put position channels on the root with an
OFFSET of zero, so readers that add the OFFSET instead agree too.
"""

import os
import re

import numpy as np
from sklearn.utils._param_validation import validate_params

# The writer lives in its own module so that motion.py can import it without
# this reader (which returns Motion); it is exported from here as well.
from ._bvh_writer import _UP_AXES, _axes, write_bvh
from ._rotations import axis_rotation, matrix_to_expmap
from ._textfile import LineError, located, read_lines
from .motion import BVHMotion, Motion
from .skeleton import Skeleton

__all__ = ["BVHMotion", "read_bvh", "write_bvh"]

_CHANNEL_NAMES = {
    f"{axis}{kind}": (kind, "XYZ".index(axis))
    for axis in "XYZ"
    for kind in ("position", "rotation")
}

# --------------------------------------------------------------------------
# reading


class _Tokens:
    """Whitespace tokens of the HIERARCHY section, each with its line number."""

    def __init__(self, lines, first_line):
        self.items = []
        for offset, line in enumerate(lines):
            for tok in re.findall(r"[{}]|[^\s{}]+", line):
                self.items.append((tok, first_line + offset))
        self.pos = 0
        self.last_line = first_line + max(len(lines) - 1, 0)

    def peek(self):
        return self.items[self.pos] if self.pos < len(self.items) else (None, self.last_line)

    def next(self, what):
        tok, line = self.peek()
        if tok is None:
            raise located(line, f"the hierarchy ends early; expected {what}")
        self.pos += 1
        return tok, line

    def expect(self, literal):
        tok, line = self.next(repr(literal))
        if tok != literal:
            raise located(line, f"expected {literal!r}, found {tok!r}")
        return line

    def number(self, what):
        tok, line = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise located(line, f"expected a number for {what}, found {tok!r}") from None
        if not np.isfinite(value):
            raise located(line, f"{what} is not finite ({tok!r})")
        return value

    def rest_of_line(self, line):
        """Tokens that remain on ``line`` before any brace."""
        words = []
        while True:
            tok, tok_line = self.peek()
            if tok is None or tok_line != line or tok in "{}":
                return words
            words.append(tok)
            self.pos += 1


def _parse_joint(tokens, keyword_line, parent, joints, end_sites):
    words = tokens.rest_of_line(keyword_line)
    if not words:
        raise located(keyword_line, "a joint needs a name")
    index = len(joints)
    name = " ".join(words)
    if any(j["name"] == name for j in joints):
        raise located(keyword_line, f"a second joint named {name!r} (joint names must be unique)")
    joint = {"name": name, "parent": parent, "offset": None, "channels": None, "line": keyword_line}
    joints.append(joint)
    tokens.expect("{")
    while True:
        tok, line = tokens.next("'}' closing joint " + repr(joint["name"]))
        if tok == "}":
            break
        upper = tok.upper()
        if upper == "OFFSET":
            if joint["offset"] is not None:
                raise located(line, f"a second OFFSET in joint {joint['name']!r}")
            joint["offset"] = [tokens.number("OFFSET") for _ in range(3)]
        elif upper == "CHANNELS":
            if joint["channels"] is not None:
                raise located(line, f"a second CHANNELS line in joint {joint['name']!r}")
            count_tok, count_line = tokens.next("the channel count")
            if not re.fullmatch(r"[0-9]{1,2}", count_tok):
                raise located(count_line, f"expected a channel count, found {count_tok!r}")
            names = []
            for _ in range(int(count_tok)):
                name, name_line = tokens.next("a channel name")
                key = name[0].upper() + name[1:].lower() if name else name
                if key not in _CHANNEL_NAMES:
                    raise located(
                        name_line,
                        f"unknown channel {name!r} (expected one of {sorted(_CHANNEL_NAMES)})",
                    )
                if key in names:
                    raise located(name_line, f"channel {name!r} repeated in one joint")
                names.append(key)
            joint["channels"] = names
        elif upper == "JOINT":
            _parse_joint(tokens, line, index, joints, end_sites)
        elif upper == "END":
            tokens.rest_of_line(line)  # "Site" (and any label some exporters add)
            tokens.expect("{")
            tok, line = tokens.next("OFFSET")
            if tok.upper() != "OFFSET":
                raise located(line, f"expected OFFSET in an End Site, found {tok!r}")
            if index in end_sites:
                raise located(line, f"a second End Site in joint {joint['name']!r}")
            end_sites[index] = [tokens.number("End Site OFFSET") for _ in range(3)]
            tokens.expect("}")
        else:
            raise located(line, f"unexpected {tok!r} in joint {joint['name']!r}")
    if joint["offset"] is None:
        raise located(joint["line"], f"joint {joint['name']!r} has no OFFSET")
    if joint["channels"] is None:
        joint["channels"] = []


def _parse_hierarchy(lines, first_line):
    tokens = _Tokens(lines, first_line)
    tok, line = tokens.next("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise located(line, f"a BVH file starts with HIERARCHY, found {tok!r}")
    tok, line = tokens.next("ROOT")
    if tok.upper() != "ROOT":
        raise located(line, f"expected ROOT, found {tok!r}")
    joints, end_sites = [], {}
    _parse_joint(tokens, line, -1, joints, end_sites)
    tok, line = tokens.peek()
    if tok is not None:
        if tok.upper() == "ROOT":
            raise located(line, "files with several ROOTs are not supported")
        raise located(line, f"unexpected {tok!r} after the ROOT joint")
    return joints, end_sites


def _parse_motion(lines, first_line, n_values):
    """Parse ``Frames:``, ``Frame Time:`` and the frame lines after MOTION."""
    numbered = [(first_line + k, line.strip()) for k, line in enumerate(lines)]
    numbered = [(n, text) for n, text in numbered if text]
    if len(numbered) < 2:
        # the last line that holds anything: the MOTION line itself when nothing follows it
        end = numbered[-1][0] if numbered else first_line - 1
        raise located(end, "the MOTION section needs 'Frames:' and 'Frame Time:' lines")

    line_no, text = numbered[0]
    match = re.fullmatch(r"Frames\s*:\s*(\S+)", text, flags=re.IGNORECASE)
    if not match or not re.fullmatch(r"[0-9]+", match.group(1)):
        raise located(line_no, f"expected 'Frames: <count>', found {text!r}")
    n_frames = int(match.group(1))
    if n_frames == 0:
        raise located(line_no, "the file has no frames ('Frames: 0')")

    line_no, text = numbered[1]
    match = re.fullmatch(r"Frame\s+Time\s*:\s*(\S+)", text, flags=re.IGNORECASE)
    try:
        frame_time = float(match.group(1)) if match else None
    except ValueError:
        frame_time = None
    # 1 / frame_time, the frame rate, must be finite too
    if frame_time is None or not np.isfinite(frame_time) or not frame_time > 1e-12:
        raise located(line_no, f"expected 'Frame Time: <positive seconds>', found {text!r}")

    rows = numbered[2:]
    if len(rows) != n_frames:
        where = rows[n_frames][0] if len(rows) > n_frames else first_line + len(lines) - 1
        raise located(
            where, f"'Frames: {n_frames}' was declared but the file has {len(rows)} frame line(s)"
        )
    values = np.empty((n_frames, n_values))
    for t, (line_no, text) in enumerate(rows):
        words = text.split()
        if len(words) != n_values:
            raise located(
                line_no, f"expected {n_values} values (one per channel), found {len(words)}"
            )
        try:
            values[t] = [float(w) for w in words]
        except ValueError:
            bad = next(w for w in words if not _is_float(w))
            raise located(line_no, f"{bad!r} is not a number") from None
        if not np.all(np.isfinite(values[t])):
            raise located(line_no, "NaN or infinite value in a frame")
    return values, frame_time


def _is_float(word):
    try:
        float(word)
    except ValueError:
        return False
    return True


@validate_params(
    {"path": [str, os.PathLike], "up_axis": [_UP_AXES], "units": [str, None]},
    prefer_skip_nested_validation=True,
)
def read_bvh(path, *, up_axis="y", units=None):
    """Read a BVH file into the package's channel layout.

    Parameters
    ----------
    path : str or os.PathLike
        The BVH file.
    up_axis : {"y", "z"}, default="y"
        The file's vertical axis; see the module notes for how axes map. The
        result is always z up.
    units : str, default=None
        The length unit of the file's offsets and positions (``"cm"``,
        ``"in"``...): BVH files do not say, so the caller may. It becomes
        ``motion.skeleton.units`` and labels drawings.

    Returns
    -------
    motion : Motion
        ``motion.skeleton``, ``motion.channels`` (absolute root),
        ``motion.frame_time``, ``motion.frame_rate``, the channel layout and
        Euler orders of each joint (for writing back) and the End Sites.

    Raises
    ------
    ValueError
        For a malformed file; the message names the file and the line (a
        missing MOTION section, a wrong number of values on a frame line, a
        value that is not a number, an unknown channel name, a repeated joint
        name, no frames, ...).

    Notes
    -----
    Joints keep the file's order (a depth-first walk of the hierarchy).
    Rotation channels compose in their listed order as intrinsic rotations:
    ``Zrotation Xrotation Yrotation`` gives ``R = R_z R_x R_y`` on column
    vectors. Any number (0 to 3) of rotation and position channels per joint
    is accepted.

    Examples
    --------
    >>> import tempfile, os
    >>> from skgru.mocap import read_bvh
    >>> text = '''HIERARCHY
    ... ROOT hips
    ... {
    ...   OFFSET 0 0 0
    ...   CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    ...   JOINT knee
    ...   {
    ...     OFFSET 0 -400 0
    ...     CHANNELS 3 Zrotation Xrotation Yrotation
    ...     End Site
    ...     {
    ...       OFFSET 0 -400 0
    ...     }
    ...   }
    ... }
    ... MOTION
    ... Frames: 1
    ... Frame Time: 0.0333333
    ... 0 900 0 0 0 0 0 0 0
    ... '''
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "tiny.bvh")
    ...     with open(path, "w") as f:
    ...         _ = f.write(text)
    ...     motion = read_bvh(path)
    >>> motion.positions()[0]   # z up after reading a y-up file
    array([[  0.,   0., 900.],
           [  0.,   0., 500.]])
    """
    up_axis, Q = _axes(up_axis)
    lines = read_lines(path, "a BVH file")
    try:
        joints, end_sites, values, frame_time = _parse_bvh(lines)
    except LineError as exc:
        raise exc.in_file(path) from None
    except RecursionError:
        raise located(1, "the joints are nested too deeply to read").in_file(path) from None

    n_frames, n_joints = values.shape[0], len(joints)
    file_offsets = np.array([j["offset"] for j in joints])
    to_package = Q.T
    channels = np.empty((n_frames, n_joints, 6))
    column = 0
    for index, joint in enumerate(joints):
        rotation = np.broadcast_to(np.eye(3), (n_frames, 3, 3))
        translation = np.tile(file_offsets[index], (n_frames, 1))
        for kind, axis in (_CHANNEL_NAMES[name] for name in joint["channels"]):
            if kind == "rotation":
                rotation = rotation @ axis_rotation(axis, np.deg2rad(values[:, column]))
            else:
                translation[:, axis] = values[:, column]
            column += 1
        # a rotation R in file axes is Q^T R Q in package axes
        channels[:, index, 0:3] = matrix_to_expmap(to_package @ rotation @ Q)
        channels[:, index, 3:6] = translation @ Q  # row-vector form of Q^T t

    skeleton = Skeleton(
        [j["name"] for j in joints], [j["parent"] for j in joints], file_offsets @ Q, units=units
    )
    # An End Site belongs to a leaf; one beside child joints marks nothing.
    leaves = set(skeleton.leaves)
    end_sites = {
        k: np.asarray(v, dtype=np.float64) @ Q for k, v in end_sites.items() if k in leaves
    }
    return Motion(
        skeleton=skeleton,
        channels=channels.reshape(n_frames, 6 * n_joints),
        frame_time=frame_time,
        channel_specs=tuple(tuple(j["channels"]) for j in joints),
        end_sites=end_sites,
        up_axis=up_axis,
    )


def _parse_bvh(lines):
    """Joints, End Sites, frame values and frame time of a BVH file's lines."""
    motion_at = next(
        (k for k, line in enumerate(lines) if line.strip().upper().startswith("MOTION")), None
    )
    if motion_at is None:
        raise located(max(len(lines), 1), "end of file reached without a MOTION section")
    if lines[motion_at].strip().upper() != "MOTION":
        found = lines[motion_at].strip()
        raise located(motion_at + 1, f"expected 'MOTION' alone on its line, found {found!r}")
    joints, end_sites = _parse_hierarchy(lines[:motion_at], first_line=1)
    n_values = sum(len(j["channels"]) for j in joints)
    values, frame_time = _parse_motion(lines[motion_at + 1 :], motion_at + 2, n_values)
    return joints, end_sites, values, frame_time
