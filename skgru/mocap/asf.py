"""Reading Acclaim skeleton files (ASF), as the CMU motion-capture database uses them.

An ASF file describes a skeleton as *bones*, each with a rest vector
(``direction`` and ``length``), a frame of its own (``axis``) and the degrees
of freedom an AMC file gives it (``dof``); ``:root`` and ``:hierarchy``
attach them. :func:`read_asf` turns them into the package's joints; its
notes give the conventions (units, rotation orders, axes).
"""

import os
import re
from typing import NamedTuple

import numpy as np
from sklearn.utils._param_validation import StrOptions, validate_params

from ._rotations import axis_rotation
from ._textfile import LineError, located, read_lines
from .skeleton import Skeleton

__all__ = ["AcclaimSkeleton", "read_asf"]

BONE_DOFS = ("rx", "ry", "rz", "tx", "ty", "tz", "l")
ROOT_DOFS = ("TX", "TY", "TZ", "RX", "RY", "RZ")
_LENGTH_UNITS = ("mm", "cm", "m", "in", "inch", "inches", "ft", "feet", "meter", "meters")
_UP_AXES = StrOptions({"y", "z", "Y", "Z"})  # either case, as read_bvh

# Package axes from file axes, as read_bvh maps them (Q maps package to file).
_AXES_TO_FILE = {
    "z": np.eye(3),
    "y": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}


class AcclaimBone(NamedTuple):
    """One bone of an ASF file, in the file's axes and the skeleton's units."""

    name: str
    parent: str
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str
    dofs: tuple
    limits: tuple

    @property
    def vector(self):
        """The bone at rest: ``length`` along the unit ``direction``."""
        return self.length * self.direction


class AcclaimRoot(NamedTuple):
    """The ``:root`` of an ASF file, in the file's axes and the skeleton's units."""

    order: tuple
    axis_order: str
    position: np.ndarray
    orientation: np.ndarray


def fixed_axis_rotation(angles_by_axis, order):
    """``R_{o3} R_{o2} R_{o1}``: the rotations of ``order`` applied in turn.

    ``angles_by_axis`` maps an axis letter (``"X"``...) to angles in radians
    (arrays of one shape).
    """
    R = None
    for letter in order:
        step = axis_rotation(letter, angles_by_axis[letter])
        R = step if R is None else step @ R
    return R


class AcclaimSkeleton(Skeleton):
    """The skeleton of an ASF file: package joints, and the bones behind them.

    :func:`read_asf` builds it; :func:`~skgru.mocap.read_amc` needs it to
    read motion. As a :class:`Skeleton` it has one joint for the root, one at
    the start of every bone (named after the bone, carrying its rotation) and
    one at the end of every bone without children (``<bone>_end``); see the
    notes of :func:`read_asf`.

    Parameters
    ----------
    root : AcclaimRoot
        The ``:root`` section.
    bones : sequence of AcclaimBone
        The bones, each naming its parent (``"root"`` or another bone).
    up_axis : {"y", "z"}, default="y"
        The file's vertical axis.
    angle_unit : {"deg", "rad"}, default="deg"
        The ``:units angle`` of the file, the default for AMC files.
    length_multiplier : float, default=1.0
        The ``:units length`` of the file (lengths are already divided by
        it); AMC translations are divided by it too.
    units : str, default=None
        The length unit, for drawings.

    Attributes
    ----------
    acclaim_root : AcclaimRoot
    acclaim_bones : dict of str to AcclaimBone
        The bones by name, in joint order.
    joint_bones : tuple of str or None
        For each joint, the bone whose rotation it carries (``"root"`` for
        joint 0, None for the ``_end`` joints).
    bone_ends : dict of str to int
        For each bone, the index of a joint at its end.
    up_axis, angle_unit, length_multiplier
        As given.

    See Also
    --------
    read_asf : Read one from a file.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import AcclaimSkeleton
    >>> from skgru.mocap.asf import AcclaimBone, AcclaimRoot
    >>> root = AcclaimRoot(("TX", "TY", "TZ", "RX", "RY", "RZ"), "XYZ", np.zeros(3), np.zeros(3))
    >>> thigh = AcclaimBone("lfemur", "root", np.array([0.0, -1.0, 0.0]), 40.0, np.zeros(3),
    ...                     "XYZ", ("rx",), ())
    >>> skel = AcclaimSkeleton(root, [thigh], units="cm")
    >>> skel.names, skel.bone_ends
    (('root', 'lfemur', 'lfemur_end'), {'lfemur': 2})
    """

    def __init__(
        self, root, bones, *, up_axis="y", angle_unit="deg", length_multiplier=1.0, units=None
    ):
        by_name = {}
        for bone in bones:
            if bone.name in by_name or bone.name == "root":
                raise ValueError(f"bone names must be unique and not 'root'; {bone.name!r} is not")
            by_name[bone.name] = bone
        children = {"root": []}
        for bone in bones:
            if bone.parent != "root" and bone.parent not in by_name:
                raise ValueError(f"bone {bone.name!r} has the unknown parent {bone.parent!r}")
            children.setdefault(bone.parent, []).append(bone.name)
        if up_axis.lower() not in _AXES_TO_FILE:
            raise ValueError(f"up_axis must be 'y' or 'z', got {up_axis!r}")
        Q = _AXES_TO_FILE[up_axis.lower()]

        names, parents, offsets, joint_bones = ["root"], [-1], [np.zeros(3)], ["root"]
        bone_joint, bone_ends, stack = {}, {}, list(reversed(children["root"]))
        while stack:
            name = stack.pop()
            bone = by_name[name]
            parent = 0 if bone.parent == "root" else bone_joint[bone.parent]
            start = np.zeros(3) if bone.parent == "root" else by_name[bone.parent].vector
            bone_joint[name] = len(names)
            if bone.parent != "root":
                bone_ends.setdefault(bone.parent, len(names))
            names.append(name)
            parents.append(parent)
            offsets.append(start @ Q)
            joint_bones.append(name)
            kids = children.get(name, [])
            if not kids:
                end = f"{name}_end"
                while end in by_name:
                    end += "_"
                bone_ends[name] = len(names)
                names.append(end)
                parents.append(bone_joint[name])
                offsets.append(bone.vector @ Q)
                joint_bones.append(None)
            stack.extend(reversed(kids))
        unattached = sorted(set(by_name) - set(bone_joint))
        if unattached:
            raise ValueError(f"bones not attached to the root through the hierarchy: {unattached}")

        super().__init__(names, parents, np.array(offsets), units=units)
        self.acclaim_root = root
        self.acclaim_bones = {name: by_name[name] for name in joint_bones[1:] if name is not None}
        self.joint_bones = tuple(joint_bones)
        self.bone_ends = bone_ends
        self.up_axis = up_axis.lower()
        self.angle_unit = angle_unit
        self.length_multiplier = float(length_multiplier)

    @property
    def axes_to_file(self):
        """The matrix ``Q`` that maps package coordinates to the file's."""
        return _AXES_TO_FILE[self.up_axis]

    def axis_matrix(self, name):
        """The frame ``C`` of a bone (or of ``"root"``), in the file's axes.

        Parameters
        ----------
        name : str
            A bone name, or ``"root"``.

        Returns
        -------
        C : ndarray of shape (3, 3)
        """
        if name == "root":
            angles, order = self.acclaim_root.orientation, self.acclaim_root.axis_order
        else:
            bone = self.acclaim_bones[name]
            angles, order = bone.axis, bone.axis_order
        return fixed_axis_rotation(dict(zip("XYZ", angles)), order)


# --------------------------------------------------------------------------
# parsing


def _content_lines(lines):
    """``(line number, text)`` of the lines with content, comments removed."""
    out = []
    for number, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if text:
            out.append((number, text))
    return out


def _sections(content, last_line):
    """The file's ``:keyword`` sections: keyword -> (line, header words, body)."""
    sections = {}
    current = None
    for number, text in content:
        if text.startswith(":"):
            words = text.split()
            key = words[0].lower()
            if key in sections:
                raise located(number, f"a second {words[0]} section")
            current = (number, words[1:], [])
            sections[key] = current
        elif current is None:
            raise located(number, f"expected a ':keyword' section before {text!r}")
        else:
            current[2].append((number, text))
    if not sections:
        raise located(max(last_line, 1), "no ':keyword' sections; is this an ASF file?")
    return sections


def _number(word, line, what, *, finite=True):
    try:
        value = float(word)
    except ValueError:
        raise located(line, f"expected a number for {what}, found {word!r}") from None
    if finite and not np.isfinite(value):
        raise located(line, f"{what} is not finite ({word!r})")
    return value


def _numbers(words, count, line, what):
    if len(words) != count:
        raise located(line, f"{what} needs {count} number(s), found {len(words)} value(s)")
    return np.array([_number(w, line, what) for w in words])


def _order_letters(word, line, what):
    letters = word.upper()
    if len(letters) != 3 or set(letters) != set("XYZ"):
        raise located(line, f"{what} must be an order of the letters X, Y and Z, found {word!r}")
    return letters


def _parse_units(section):
    """``(length multiplier, length unit or None, angle unit)`` of ``:units``."""
    multiplier, unit, angle = 1.0, None, "deg"
    seen = set()
    for number, text in section[2] if section else ():
        words = text.split()
        key = words[0].lower()
        if key in seen:
            raise located(number, f"a second '{words[0]}' in :units")
        seen.add(key)
        if len(words) != 2:
            raise located(number, f"expected '<name> <value>' in :units, found {text!r}")
        if key == "mass":
            _number(words[1], number, "the mass unit")
        elif key == "length":
            if words[1].lower() in _LENGTH_UNITS:
                unit = words[1].lower()
            else:
                multiplier = _number(words[1], number, "the length multiplier")
                if multiplier <= 0:
                    raise located(
                        number, f"the length multiplier must be positive, found {words[1]!r}"
                    )
        elif key == "angle":
            angle = words[1].lower()
            if angle not in ("deg", "rad"):
                raise located(number, f"the angle unit must be 'deg' or 'rad', found {words[1]!r}")
        else:
            raise located(number, f"unknown unit {words[0]!r} (expected mass, length or angle)")
    return multiplier, unit, angle


def _parse_root(section, last_line, angle_scale, length_scale):
    if section is None:
        raise located(last_line, "the file has no :root section")
    fields = {}
    for number, text in section[2]:
        words = text.split()
        key = words[0].lower()
        if key in fields:
            raise located(number, f"a second '{words[0]}' in :root")
        if key == "order":
            order = tuple(w.upper() for w in words[1:])
            bad = [w for w in words[1:] if w.upper() not in ROOT_DOFS]
            if bad or not order or len(set(order)) != len(order):
                raise located(
                    number,
                    f"the root order must name each of {list(ROOT_DOFS)} at most once, "
                    f"found {words[1:]}",
                )
            fields[key] = order
        elif key == "axis":
            if len(words) != 2:
                raise located(number, f"expected 'axis <order>' in :root, found {text!r}")
            fields[key] = _order_letters(words[1], number, "the root axis")
        elif key in ("position", "orientation"):
            fields[key] = _numbers(words[1:], 3, number, f"the root {key}")
        else:
            raise located(number, f"unknown field {words[0]!r} in :root")
    for key in ("order", "axis"):
        if key not in fields:
            raise located(section[0], f"the :root section has no '{key}'")
    return AcclaimRoot(
        order=fields["order"],
        axis_order=fields["axis"],
        position=fields.get("position", np.zeros(3)) / length_scale,
        orientation=fields.get("orientation", np.zeros(3)) * angle_scale,
    )


_LIMIT = re.compile(r"\(\s*([^\s()]+)\s+([^\s()]+)\s*\)")


def _parse_limits(body, start, line):
    """The ``(min, max)`` pairs that start at ``body[start]``; next index too."""
    text = body[start][1].split(None, 1)[1] if len(body[start][1].split()) > 1 else ""
    pieces = [(line, text)]
    k = start + 1
    while k < len(body) and body[k][1].startswith("("):
        pieces.append(body[k])
        k += 1
    limits = []
    for number, piece in pieces:
        leftover = _LIMIT.sub("", piece).strip()
        if leftover:
            raise located(number, f"expected limits as '(min max)' pairs, found {leftover!r}")
        for low, high in _LIMIT.findall(piece):
            pair = (
                _number(low, number, "a limit", finite=False),
                _number(high, number, "a limit", finite=False),
            )
            if np.isnan(pair).any():
                raise located(number, "a limit is NaN")
            limits.append(pair)
    return tuple(limits), k


def _bone_field(bone, key, words, number):
    if key in bone:
        where = f"bone {bone['name']!r}" if "name" in bone else "this bone"
        raise located(number, f"a second '{key}' in {where}")
    if key == "id":
        if len(words) != 1 or not re.fullmatch(r"[0-9]+", words[0]):
            raise located(number, f"expected 'id <number>', found {' '.join(['id', *words])!r}")
        bone[key] = int(words[0])
    elif key == "name":
        if len(words) != 1:
            raise located(number, f"a bone name is one word, found {words}")
        bone[key] = words[0]
    elif key == "direction":
        bone[key] = _numbers(words, 3, number, "the direction")
    elif key == "length":
        bone[key] = _numbers(words, 1, number, "the length")[0]
        if bone[key] < 0:
            raise located(number, f"the length must not be negative, found {words[0]!r}")
    elif key == "axis":
        if len(words) != 4:
            raise located(
                number, f"expected 'axis <x> <y> <z> <order>', found {len(words)} value(s)"
            )
        bone[key] = (
            _numbers(words[:3], 3, number, "the axis"),
            _order_letters(words[3], number, "the axis order"),
        )
    elif key == "dof":
        dofs = tuple(w.lower() for w in words)
        bad = [w for w in words if w.lower() not in BONE_DOFS]
        if bad:
            raise located(number, f"unknown dof {bad[0]!r} (expected some of {list(BONE_DOFS)})")
        if not dofs or len(set(dofs)) != len(dofs):
            raise located(
                number, f"the dofs must name each of {list(BONE_DOFS)} at most once, found {words}"
            )
        bone[key] = dofs
    elif key in ("bodymass", "cofmass"):
        bone[key] = _numbers(words, 1, number, key)
    else:
        raise located(number, f"unknown bone field {key!r}")


def _finish_bone(bone, angle_scale, length_scale):
    line = bone["line"]
    for key in ("name", "direction", "length", "axis"):
        if key not in bone:
            raise located(line, f"the bone that starts here has no '{key}'")
    name = bone["name"]
    if name.lower() == "root":
        raise located(line, "a bone cannot be called 'root' (that is the root's name)")
    norm = float(np.linalg.norm(bone["direction"]))
    if norm == 0.0 and bone["length"] > 0:
        raise located(line, f"bone {name!r} has a length but its direction is zero")
    dofs = bone.get("dof", ())
    limits = bone.get("limits", ())
    if limits and len(limits) != len(dofs):
        raise located(
            bone["limits_line"], f"bone {name!r} has {len(dofs)} dof(s) but {len(limits)} limit(s)"
        )
    angles, order = bone["axis"]
    return AcclaimBone(
        name=name,
        parent="",
        direction=bone["direction"] / norm if norm > 0 else np.zeros(3),
        length=float(bone["length"]) / length_scale,
        axis=angles * angle_scale,
        axis_order=order,
        dofs=dofs,
        limits=limits,
    )


def _parse_bonedata(section, angle_scale, length_scale):
    """The bones of ``:bonedata``, in file order, and the line of each."""
    bones, lines, current = [], {}, None
    body = section[2] if section else []
    k = 0
    while k < len(body):
        number, text = body[k]
        words = text.split()
        key = words[0].lower()
        if current is None:
            if key != "begin" or len(words) != 1:
                raise located(number, f"expected 'begin' to open a bone, found {text!r}")
            current = {"line": number}
        elif key == "begin":
            raise located(number, "'begin' inside a bone: the bone before has no 'end'")
        elif key == "end":
            if len(words) != 1:
                raise located(number, f"expected 'end' alone on its line, found {text!r}")
            bone = _finish_bone(current, angle_scale, length_scale)
            if bone.name in lines:
                raise located(current["line"], f"a second bone named {bone.name!r}")
            bones.append(bone)
            lines[bone.name] = current["line"]
            current = None
        elif key == "limits":
            if "limits" in current:
                raise located(number, "a second 'limits' in this bone")
            current["limits"], k = _parse_limits(body, k, number)
            current["limits_line"] = number
            continue
        else:
            _bone_field(current, key, words[1:], number)
        k += 1
    if current is not None:
        raise located(body[-1][0], "the last bone has no 'end' (is the file cut short?)")
    return bones, lines


def _parse_hierarchy(section, bones, bone_lines, last_line):
    """Each bone's parent, and the bones in the order the hierarchy lists them."""
    if section is None:
        if bones:
            raise located(last_line, "the file has bones but no :hierarchy section")
        return {}, []
    body = section[2]
    if not body or body[0][1].lower() != "begin":
        where = body[0][0] if body else section[0]
        raise located(where, "the :hierarchy must start with 'begin'")
    if len(body) < 2 or body[-1][1].lower() != "end":
        raise located(body[-1][0], "the :hierarchy must close with 'end' (is the file cut short?)")
    known = {b.name for b in bones}
    parent_of, listed = {}, []
    for number, text in body[1:-1]:
        words = text.split()
        if len(words) < 2:
            raise located(
                number, f"expected '<parent> <child> ...' in the hierarchy, found {text!r}"
            )
        for name in words:
            if name != "root" and name not in known:
                raise located(number, f"bone {name!r} of the hierarchy is not defined in :bonedata")
        for child in words[1:]:
            if child == "root":
                raise located(number, "the root cannot be the child of a bone")
            if child in parent_of:
                raise located(number, f"bone {child!r} is given a second parent")
            parent_of[child] = words[0]
            listed.append(child)
    for bone in bones:
        if bone.name not in parent_of:
            raise located(bone_lines[bone.name], f"bone {bone.name!r} is not in the :hierarchy")
    return parent_of, listed


@validate_params(
    {"path": [str, os.PathLike], "up_axis": [_UP_AXES], "units": [str, None]},
    prefer_skip_nested_validation=True,
)
def read_asf(path, *, up_axis="y", units=None):
    """Read an Acclaim skeleton file (ASF) into a skeleton.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.asf`` file.
    up_axis : {"y", "z"}, default="y"
        The file's vertical axis (y for the CMU database); the result is z
        up, as :func:`~skgru.mocap.read_bvh` makes it.
    units : str, default=None
        The length unit of the result (the file's lengths divided by its
        ``:units length`` multiplier), for drawings; default: the unit the
        file names, if it names one (the CMU files do not: theirs is
        inches).

    Returns
    -------
    skeleton : AcclaimSkeleton
        A :class:`Skeleton` whose joints are the root, the start of every bone
        and the end of every bone without children; it also keeps the bones'
        axes and dofs, which :func:`~skgru.mocap.read_amc` needs.

    Raises
    ------
    ValueError
        For a malformed file; the message names the file and the line (a bone
        of the hierarchy that :bonedata does not define, an unknown dof, a
        bone without ``end``, a value that is not a number, ...).

    See Also
    --------
    read_amc : Read the motion of this skeleton.

    Notes
    -----
    **Joints.** The package's joints have 6 channels each: a rotation
    relative to the parent joint and an offset in the parent joint's frame.
    Joint 0 is the root; every bone then has a joint at its *start*, named
    after it, that carries the bone's rotation (as a BVH joint does), and a
    bone without children gets one more joint at its *end*, named
    ``<bone>_end``. So the joints' positions are the root and the end of
    every bone: a bone ends where its children start
    (:attr:`AcclaimSkeleton.bone_ends` gives the joint at each bone's end).
    Bones are visited depth first, in the order the hierarchy lists them.

    **Angles.** ``axis``, ``orientation`` and ``limits`` are in the
    ``:units angle`` of the file (``deg``, the default, or ``rad``).

    **Rotation orders.** An order such as ``axis ... XYZ``, ``dof rx ry rz``
    or ``order ... RX RY RZ`` applies the first named rotation first, about
    fixed axes: ``R = R_z R_y R_x`` on column vectors. The three ``axis``
    (and ``orientation``) values are the angles about x, y and z, in that
    position. A bone's motion ``M`` (its AMC rotations, in its ``dof`` order)
    acts in its own frame ``C`` (from ``axis``): in the file's axes the bone
    turns by ``C M C^T`` relative to its parent. The root turns by
    ``C M C^T`` too, with ``C`` from its ``orientation`` and ``axis`` order,
    so a skeleton at rest has the pose the file's directions draw.

    **Translations.** The root's AMC translation is added to its
    ``position``; a bone's ``tx ty tz`` move its end along its own axes and
    ``l`` lengthens it.

    **Lengths.** Every length (bone lengths, the root's position, AMC
    translations) is the file's value divided by the ``:units length``
    multiplier, as the Acclaim format defines it: for the CMU database
    (multiplier 0.45) this gives inches. A file does not name its unit; pass
    ``units`` to label drawings (a unit name in place of the multiplier, as
    in ``length mm``, is read as that unit with a multiplier of 1).

    **Axes.** The files are y up; with ``up_axis="y"`` they are turned into
    the package's z-up frame as :func:`~skgru.mocap.read_bvh` turns BVH
    files (the file's ``(x, y, z)`` is the package's ``(y, z, x)``).

    Unknown sections (``:documentation`` and the like) are skipped; unknown
    fields inside ``:root``, ``:units`` and bones are errors.

    Examples
    --------
    >>> import os, tempfile
    >>> from skgru.mocap import read_asf
    >>> text = '''
    ... :units
    ...   length 1.0
    ...   angle deg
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
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "leg.asf")
    ...     with open(path, "w") as f:
    ...         _ = f.write(text)
    ...     skel = read_asf(path, units="cm")
    >>> skel.names
    ('root', 'thigh', 'thigh_end')
    >>> skel.offsets[2]            # 40 cm down, z up
    array([  0.,   0., -40.])
    """
    lines = read_lines(path, "an ASF file")
    try:
        return _build_asf(lines, up_axis.lower(), units)
    except LineError as exc:
        raise exc.in_file(path) from None


def _build_asf(lines, up_axis, units):
    content = _content_lines(lines)
    last_line = max(len(lines), 1)
    sections = _sections(content, last_line)
    multiplier, named_unit, angle_unit = _parse_units(sections.get(":units"))
    angle_scale = np.pi / 180.0 if angle_unit == "deg" else 1.0
    root = _parse_root(sections.get(":root"), last_line, angle_scale, multiplier)
    bones, bone_lines = _parse_bonedata(sections.get(":bonedata"), angle_scale, multiplier)
    parent_of, listed = _parse_hierarchy(sections.get(":hierarchy"), bones, bone_lines, last_line)
    by_name = {b.name: b._replace(parent=parent_of[b.name]) for b in bones}
    # Children follow the hierarchy's order, which gives the joints theirs.
    ordered = [by_name[name] for name in listed]
    try:
        return AcclaimSkeleton(
            root,
            ordered,
            up_axis=up_axis,
            angle_unit=angle_unit,
            length_multiplier=multiplier,
            units=units if units is not None else named_unit,
        )
    except ValueError as exc:
        # a loop in the hierarchy: its bones never reach the root
        raise located(sections[":hierarchy"][0], str(exc)) from None
