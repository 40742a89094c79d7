"""Mutated BVH, ASF and AMC files give a correct read or a ValueError with file and line.

Hypothesis deletes, duplicates and alters tokens and lines of valid files (and
cuts them short). Whatever it makes, the readers must either read it, and
then give motion that is finite and survives writing and reading back as BVH,
or raise a ValueError whose message starts with ``"<path>, line <n>: "``
for a line of that file: never another exception, never a message without a
place.
"""

import os
import re
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from skgru.mocap import read_amc, read_asf, read_bvh

pytestmark = pytest.mark.slow

BVH = """\
HIERARCHY
ROOT Hips
{
  OFFSET 0.0 0.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftUpLeg
  {
    OFFSET 9.0 0.0 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftLeg
    {
      OFFSET 0.0 -40.0 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0.0 -38.0 0.0
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0.0 20.0 0.0
    CHANNELS 1 Xrotation
    End Site
    {
      OFFSET 0.0 10.0 0.0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0083333
0 87 0 0 0 0 10 -20 5 30 0 0 2
1 87 0.5 5 -2 1 15 -25 5 35 0 0 3
2 86 1 10 -4 2 20 -30 5 40 0 0 4
"""

ASF = """\
# test skeleton
:version 1.10
:name VICON
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
   by hand
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0 -1 0
     length 18
     axis 0 0 20  XYZ
     dof rx ry rz
     limits (-160.0 20.0)
            (-70.0 70.0)
            (-60.0 70.0)
  end
  begin
     id 2
     name ltibia
     direction 0 -1 0
     length 17
     axis 0 0 20  XYZ
     dof rx
     limits (-10.0 170.0)
  end
  begin
     id 3
     name lowerback
     direction 0 1 0
     length 8
     axis 0 0 0  XYZ
  end
:hierarchy
  begin
    root lfemur lowerback
    lfemur ltibia
  end
"""

AMC = """\
#!OML:ASF test.asf
:FULLY-SPECIFIED
:DEGREES
1
root 1 17 3 0 10 0
lfemur 10 -5 3
ltibia 20
2
root 1.5 17 3.5 1 11 0
lfemur 15 -4 3
ltibia 25
3
root 2 17 4 2 12 0
lfemur 20 -3 3
ltibia 30
"""

# Replacement tokens: numbers of every kind, words the formats use, and junk.
POOL = [
    "0",
    "-1",
    "2.5",
    "1e3",
    "-0.0",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "7",
    "12",
    "x",
    "",
    "{",
    "}",
    "(",
    ")",
    "(0",
    "1)",
    ":",
    "#",
    "begin",
    "end",
    "root",
    "name",
    "dof",
    "rx",
    "tz",
    "l",
    "axis",
    "XYZ",
    "ZXY",
    "JOINT",
    "ROOT",
    "End",
    "Site",
    "OFFSET",
    "CHANNELS",
    "MOTION",
    "Frames:",
    "Frame",
    "Time:",
    "Xrotation",
    "Zposition",
    ":FULLY-SPECIFIED",
    ":DEGREES",
    ":RADIANS",
    ":hierarchy",
    ":bonedata",
    ":root",
    ":units",
    "length",
    "angle",
    "rad",
    "mm",
    "lfemur",
    "ltibia",
    "lowerback",
    "Hips",
    "LeftLeg",
]

_token = st.one_of(
    st.sampled_from(POOL), st.text(alphabet="0123456789.-+eE:#(){}abxyzXYZ", max_size=5)
)
_edit = st.tuples(
    st.sampled_from(
        ["del_token", "dup_token", "alter_token", "del_line", "dup_line", "truncate", "swap_lines"]
    ),
    st.integers(0, 10**6),
    st.integers(0, 10**6),
    _token,
)
_SETTINGS = settings(
    max_examples=250, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


def mutate(text, edits):
    """Apply token and line edits to ``text`` (tokens rejoined by single spaces)."""
    lines = [line.split() for line in text.splitlines()]
    for op, i, j, token in edits:
        if not lines:
            break
        k = i % len(lines)
        words = lines[k]
        if op == "del_line":
            del lines[k]
        elif op == "dup_line":
            lines.insert(k, list(words))
        elif op == "swap_lines":
            m = j % len(lines)
            lines[k], lines[m] = lines[m], lines[k]
        elif op == "truncate":
            lines = lines[:k]
            if lines and lines[-1]:
                lines[-1] = lines[-1][: j % (len(lines[-1]) + 1)]
        elif words:
            w = j % len(words)
            if op == "del_token":
                del words[w]
            elif op == "dup_token":
                words.insert(w, words[w])
            else:
                words[w] = token
    return "\n".join(" ".join(words) for words in lines) + "\n"


def _check_error(exc, path, text):
    message = str(exc)
    match = re.match(rf"{re.escape(path)}, line (\d+): \S", message)
    assert match, f"the message does not name the file and the line: {message!r}"
    n_lines = max(len(text.splitlines()), 1)
    assert 1 <= int(match.group(1)) <= n_lines, message


def _check_motion(motion, folder):
    positions = motion.positions()
    assert motion.n_frames >= 1 and np.all(np.isfinite(positions))
    # what was read can be written as BVH and read back to the same joints
    path = os.path.join(folder, "again.bvh")
    motion.write(path)
    back = read_bvh(path)
    scale = max(1.0, float(np.abs(positions).max()))
    assert np.abs(back.positions() - positions).max() <= 1e-6 * scale


def _read_each(files, read):
    """Write ``files`` ({name: text}) to a new folder and call ``read(paths, folder)``."""
    with tempfile.TemporaryDirectory() as folder:
        paths = {}
        for name, text in files.items():
            paths[name] = os.path.join(folder, name)
            with open(paths[name], "w", encoding="utf-8") as f:
                f.write(text)
        read(paths, folder)


@_SETTINGS
@given(st.lists(_edit, min_size=1, max_size=3))
# cut right after MOTION: the error once named a line past the end of the file
@example([("truncate", 275, 1, "0")])
def test_mutated_bvh(edits):
    text = mutate(BVH, edits)

    def read(paths, folder):
        try:
            motion = read_bvh(paths["walk.bvh"])
        except ValueError as exc:
            _check_error(exc, paths["walk.bvh"], text)
            return
        _check_motion(motion, folder)

    _read_each({"walk.bvh": text}, read)


@_SETTINGS
@given(st.lists(_edit, min_size=1, max_size=3))
def test_mutated_asf(edits):
    text = mutate(ASF, edits)

    def read(paths, folder):
        try:
            skeleton = read_asf(paths["test.asf"])
        except ValueError as exc:
            _check_error(exc, paths["test.asf"], text)
            return
        assert len(set(skeleton.names)) == skeleton.n_joints
        assert np.all(np.isfinite(skeleton.offsets))
        # the valid motion, with the skeleton as it now reads
        try:
            motion = read_amc(paths["test_01.amc"], skeleton)
        except ValueError as exc:
            _check_error(exc, paths["test_01.amc"], AMC)
            return
        _check_motion(motion, folder)

    _read_each({"test.asf": text, "test_01.amc": AMC}, read)


@_SETTINGS
@given(st.lists(_edit, min_size=1, max_size=3))
def test_mutated_amc(edits):
    text = mutate(AMC, edits)

    def read(paths, folder):
        skeleton = read_asf(paths["test.asf"])
        try:
            motion = read_amc(paths["test_01.amc"], skeleton)
        except ValueError as exc:
            _check_error(exc, paths["test_01.amc"], text)
            return
        _check_motion(motion, folder)

    _read_each({"test.asf": ASF, "test_01.amc": text}, read)


def test_the_unmutated_files_read():
    def read(paths, folder):
        _check_motion(read_bvh(paths["walk.bvh"]), folder)
        _check_motion(read_amc(paths["test_01.amc"], read_asf(paths["test.asf"])), folder)

    _read_each({"walk.bvh": BVH, "test.asf": ASF, "test_01.amc": AMC}, read)
