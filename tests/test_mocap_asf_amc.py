"""Tests of the Acclaim ASF/AMC readers, against positions worked out by hand."""

import numpy as np
import pytest

from skgru.mocap import (
    AcclaimSkeleton,
    Motion,
    Skeleton,
    read_amc,
    read_asf,
    read_bvh,
)
from skgru.preprocessing import MocapNormalizer

# A small skeleton in the style of the CMU files: a back, and a leg whose thigh
# frame is turned 20 degrees about z. Lengths are in file units with a length
# multiplier of 0.5, so every length read is twice the file's number.
ASF = """\
# ASF file of a test skeleton
:version 1.10
:name VICON
:units
  mass 1.0
  length 0.5
  angle deg
:documentation
   written by hand for the tests
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lowerback
     direction 0 1 0
     length 10
     axis 0 0 0  XYZ
     dof rx ry rz
     limits (-180.0 180.0)
            (-180.0 180.0)
            (-180.0 180.0)
  end
  begin
     id 2
     name lfemur
     direction 0 -1 0
     length 20
     axis 0 0 20  XYZ
     dof rx ry rz
     limits (-160.0 20.0)
            (-70.0 70.0)
            (-60.0 70.0)
  end
  begin
     id 3
     name ltibia
     direction 0 -1 0
     length 18
     axis 0 0 0  XYZ
     dof rx
     limits (-10.0 170.0)
  end
  begin
     id 4
     name lfoot
     direction 0 0 1
     length 5
     axis 0 0 0  XYZ
  end
:hierarchy
  begin
    root lowerback lfemur
    lfemur ltibia
    ltibia lfoot
  end
"""

# Frame 1: the rest pose, the root at file (1, 2, 3).
# Frame 2: the thigh turns 90 degrees about its own x axis, which its frame
#          turns 20 degrees about z.
# Frame 3: the body turns 90 degrees about the vertical (file y); the knee
#          bends -90 degrees about x.
# Frame 4: the back takes rx = 90 then ry = 90 (the dof order: rx first).
AMC = """\
#!OML:ASF test.asf
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
lowerback 0 0 0
lfemur 0 0 0
ltibia 0
2
root 1 2 3 0 0 0
lowerback 0 0 0
lfemur 90 0 0
ltibia 0
3
root 1 2 3 0 90 0
lowerback 0 0 0
lfemur 0 0 0
ltibia -90
4
root 1 2 3 0 0 0
lowerback 90 90 0
lfemur 0 0 0
ltibia 0
"""

NAMES = ("root", "lowerback", "lowerback_end", "lfemur", "ltibia", "lfoot", "lfoot_end")


def _write(folder, name, text):
    path = folder / name
    path.write_text(text)
    return path


def _to_package(file_xyz):
    """File (x, y, z), y up, as the package's z-up (x, y, z) = file (z, x, y)."""
    return np.asarray(file_xyz, dtype=float)[..., [2, 0, 1]]


def _bone_end_positions_by_hand():
    """Per frame, the file-axes positions of: root, back end, knee, ankle, toe."""
    root = np.array([2.0, 4.0, 6.0])  # file (1, 2, 3) / 0.5
    back, thigh, shin, foot = (
        np.array(v) for v in ([0, 20, 0], [0, -40, 0], [0, -36, 0], [0, 0, 10])
    )
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    frames = [
        [root, root + back, root + thigh, root + thigh + shin, root + thigh + shin + foot],
    ]
    # 90 degrees about a = (c, s, 0): v -> (a.v) a + a x v
    turned_thigh = np.array([-40 * s * c, -40 * s * s, -40 * c])
    turned_shin = 36 / 40 * turned_thigh
    turned_foot = np.array([10 * s, -10 * c, 0.0])
    frames.append(
        [
            root,
            root + back,
            root + turned_thigh,
            root + turned_thigh + turned_shin,
            root + turned_thigh + turned_shin + turned_foot,
        ]
    )
    # the knee bend sends the shin forward (+z) and the foot up (+y); then the
    # 90-degree turn about y sends +z to +x and leaves y alone
    frames.append(
        [
            root,
            root + back,
            root + thigh,
            root + thigh + [36, 0, 0],
            root + thigh + [36, 0, 0] + [0, 10, 0],
        ]
    )
    # rx = 90 sends the back (+y) to +z, then ry = 90 sends +z to +x
    frames.append(
        [root, root + [20, 0, 0], root + thigh, root + thigh + shin, root + thigh + shin + foot]
    )
    return np.array(frames)


@pytest.fixture()
def files(tmp_path):
    return _write(tmp_path, "test.asf", ASF), _write(tmp_path, "test_01.amc", AMC)


def test_asf_joints_offsets_and_units(files):
    skeleton = read_asf(files[0], units="in")
    assert isinstance(skeleton, AcclaimSkeleton) and isinstance(skeleton, Skeleton)
    assert skeleton.names == NAMES
    np.testing.assert_array_equal(skeleton.parents, [-1, 0, 1, 0, 3, 4, 5])
    # each joint sits at the end of its parent joint's bone (lengths doubled, z up)
    expected = _to_package(
        [[0, 0, 0], [0, 0, 0], [0, 20, 0], [0, 0, 0], [0, -40, 0], [0, -36, 0], [0, 0, 10]]
    )
    np.testing.assert_allclose(skeleton.offsets, expected, atol=1e-12)
    assert skeleton.units == "in"
    assert skeleton.side == ("center", "center", "center", "left", "left", "left", "left")
    assert skeleton.joint_bones == ("root", "lowerback", None, "lfemur", "ltibia", "lfoot", None)
    assert skeleton.bone_ends == {"lowerback": 2, "lfemur": 4, "ltibia": 5, "lfoot": 6}
    assert skeleton.acclaim_bones["lfemur"].limits == ((-160, 20), (-70, 70), (-60, 70))
    assert skeleton.acclaim_bones["lfoot"].dofs == ()
    np.testing.assert_allclose(
        skeleton.axis_matrix("lfemur")[:2, 0], [np.cos(np.radians(20)), np.sin(np.radians(20))]
    )
    # with no unit given, a file that names none has none
    assert read_asf(files[0]).units is None


def test_amc_positions_worked_out_by_hand(files):
    skeleton = read_asf(files[0])
    motion = read_amc(files[1], skeleton)
    assert isinstance(motion, Motion)
    assert motion.n_frames == 4 and motion.frame_rate == pytest.approx(120.0)
    positions = motion.positions()
    assert positions.shape == (4, 7, 3)
    ends = [0] + [skeleton.bone_ends[b] for b in ("lowerback", "lfemur", "ltibia", "lfoot")]
    np.testing.assert_allclose(
        positions[:, ends], _to_package(_bone_end_positions_by_hand()), atol=1e-9
    )
    # bones start where their parent bone ends: the thigh and the back at the root
    np.testing.assert_allclose(positions[:, skeleton.index("lfemur")], positions[:, 0], atol=1e-12)
    np.testing.assert_allclose(positions[:, skeleton.index("ltibia")], positions[:, 4], atol=1e-12)


def test_amc_in_radians_and_a_frame_rate(files, tmp_path):
    skeleton = read_asf(files[0])
    lines = AMC.replace(":DEGREES", ":RADIANS").splitlines()
    for k, line in enumerate(lines):
        words = line.split()
        if words and words[0] in ("lowerback", "lfemur", "ltibia"):
            lines[k] = " ".join([words[0]] + [repr(float(np.radians(float(w)))) for w in words[1:]])
        elif words and words[0] == "root":
            lines[k] = " ".join(words[:4] + [repr(float(np.radians(float(w)))) for w in words[4:]])
    radians = _write(tmp_path, "rad.amc", "\n".join(lines) + "\n")
    motion = read_amc(radians, skeleton, frame_rate=30.0)
    assert motion.frame_rate == pytest.approx(30.0)
    np.testing.assert_allclose(
        motion.positions(), read_amc(files[1], skeleton).positions(), atol=1e-9
    )


def test_amc_to_bvh_and_back_keeps_every_joint(files, tmp_path):
    skeleton = read_asf(files[0])
    rng = np.random.default_rng(0)
    # random angles for every dof, and a moving root
    out = [":FULLY-SPECIFIED", ":DEGREES"]
    for frame in range(1, 31):
        out.append(str(frame))
        root = np.r_[rng.normal(0, 5, 3), rng.uniform(-170, 170, 3)]
        out.append("root " + " ".join(f"{v:.6f}" for v in root))
        out.append("lowerback " + " ".join(f"{v:.6f}" for v in rng.uniform(-170, 170, 3)))
        out.append("lfemur " + " ".join(f"{v:.6f}" for v in rng.uniform(-170, 170, 3)))
        out.append(f"ltibia {rng.uniform(-170, 170):.6f}")
    motion = read_amc(_write(tmp_path, "random.amc", "\n".join(out) + "\n"), skeleton)
    path = tmp_path / "random.bvh"
    motion.write(path)
    back = read_bvh(path)
    assert back.skeleton.names == skeleton.names
    np.testing.assert_array_equal(back.skeleton.parents, skeleton.parents)
    size = np.ptp(motion.positions().reshape(-1, 3), axis=0).max()
    assert np.abs(back.positions() - motion.positions()).max() <= 1e-6 * size
    # the rotation orders follow the dofs: rx ry rz is BVH's Z Y X
    assert back.rotation_orders[skeleton.index("lfemur")] == "ZYX"


def test_amc_works_with_the_normalizer(files):
    motion = read_amc(files[1], read_asf(files[0]))
    # the first frame faces +x (heading 0); the inverse starts the root there
    start = tuple(motion.channels[0, 3:5])
    normalizer = MocapNormalizer(root_transform=True, initial_position=start)
    features = normalizer.fit_transform([motion.channels])
    assert features[0].shape[0] == 4 and 0 < features[0].shape[1] < motion.channels.shape[1]
    back = normalizer.inverse_transform(features)[0]
    again = Motion(motion.skeleton, back, motion.frame_time, motion.channel_specs)
    np.testing.assert_allclose(again.positions(), motion.positions(), atol=1e-9)


def test_frames_that_leave_bones_out_keep_their_last_values(files, tmp_path):
    skeleton = read_asf(files[0])
    text = AMC.replace(":FULLY-SPECIFIED\n", "").replace(
        "2\nroot 1 2 3 0 0 0\nlowerback 0 0 0\n", "2\n"
    )
    motion = read_amc(_write(tmp_path, "partial.amc", text), skeleton)
    np.testing.assert_allclose(motion.channels[1, :12], motion.channels[0, :12])
    full = read_amc(files[1], skeleton)
    np.testing.assert_allclose(motion.positions()[1, 3:], full.positions()[1, 3:], atol=1e-9)


def test_unit_names_root_position_and_orientation(tmp_path):
    text = ASF.replace("length 0.5", "length mm").replace("position 0 0 0", "position 1 0 0")
    text = text.replace("orientation 0 0 0", "orientation 0 90 0")
    skeleton = read_asf(_write(tmp_path, "mm.asf", text))
    assert skeleton.units == "mm"
    amc = "1\nroot 0 0 0 0 0 0\nlowerback 0 0 0\nlfemur 0 0 0\nltibia 0\n"
    positions = read_amc(_write(tmp_path, "rest.amc", amc), skeleton).positions()
    # at rest the orientation turns nothing; the root stands at its position
    np.testing.assert_allclose(positions[0, 0], _to_package([1, 0, 0]))
    np.testing.assert_allclose(positions[0, 2], _to_package([1, 10, 0]))
    # a motion of the root turns about the root's own axes: its rx is about the
    # file's z axis once the orientation turns x to -z
    amc = "1\nroot 0 0 0 90 0 0\nlowerback 0 0 0\nlfemur 0 0 0\nltibia 0\n"
    positions = read_amc(_write(tmp_path, "turn.amc", amc), skeleton).positions()
    np.testing.assert_allclose(positions[0, 2], _to_package([1 + 10, 0, 0]), atol=1e-9)


# --------------------------------------------------------------------------
# malformed files: a ValueError naming the file and the line


def _line(text, needle):
    return next(k for k, line in enumerate(text.splitlines(), 1) if needle in line)


def _raises(path, line, what):
    return pytest.raises(ValueError, match=rf"{path.name}, line {line}: .*{what}")


def test_hierarchy_bone_not_in_bonedata(tmp_path):
    text = ASF.replace("lfemur ltibia", "lfemur lknee")
    path = _write(tmp_path, "bad.asf", text)
    with _raises(path, _line(text, "lfemur lknee"), "'lknee' of the hierarchy is not defined"):
        read_asf(path)


def test_unknown_dof(tmp_path):
    text = ASF.replace("dof rx\n", "dof rw\n")
    path = _write(tmp_path, "bad.asf", text)
    with _raises(path, _line(text, "dof rw"), "unknown dof 'rw'"):
        read_asf(path)


def test_bad_asf_fields(tmp_path):
    text = ASF.replace("length 18", "length eighteen")
    path = _write(tmp_path, "bad.asf", text)
    with _raises(path, _line(text, "eighteen"), "expected a number"):
        read_asf(path)
    text = ASF.replace("    lfemur ltibia\n", "")
    path = _write(tmp_path, "bad.asf", text)
    with _raises(path, _line(text, "name ltibia") - 2, "'ltibia' is not in the :hierarchy"):
        read_asf(path)
    text = ASF.replace("limits (-10.0 170.0)", "limits (-10.0 170.0) (0 1)")
    path = _write(tmp_path, "bad.asf", text)
    with _raises(path, _line(text, "(0 1)"), "1 dof.*2 limit"):
        read_asf(path)


def test_truncated_asf(tmp_path):
    text = ASF[: ASF.index("     axis 0 0 0  XYZ\n  end\n:hierarchy")]
    path = _write(tmp_path, "cut.asf", text)
    with _raises(path, len(text.splitlines()), "no 'end'"):
        read_asf(path)


@pytest.fixture()
def skeleton(tmp_path):
    return read_asf(_write(tmp_path, "test.asf", ASF))


def test_wrong_number_of_values_on_an_amc_line(skeleton, tmp_path):
    text = AMC.replace("lfemur 90 0 0", "lfemur 90 0")
    path = _write(tmp_path, "bad.amc", text)
    with _raises(path, _line(text, "lfemur 90 0"), "'lfemur' needs 3 value.*found 2"):
        read_amc(path, skeleton)


def test_frame_number_out_of_sequence(skeleton, tmp_path):
    text = AMC.replace("\n3\n", "\n5\n")
    path = _write(tmp_path, "bad.amc", text)
    line = text.splitlines().index("5") + 1
    with _raises(path, line, "frame number 5 is out of sequence .expected 3"):
        read_amc(path, skeleton)


def test_truncated_amc(skeleton, tmp_path):
    text = AMC[: AMC.rindex("lfemur")]
    path = _write(tmp_path, "cut.amc", text)
    with _raises(path, len(text.splitlines()), r"frame 4 lacks \['lfemur', 'ltibia'\].*cut short"):
        read_amc(path, skeleton)
    text = AMC[: AMC.rindex(" 0 0\nltibia")]
    path = _write(tmp_path, "cut2.amc", text)
    with _raises(path, len(text.splitlines()), "'lfemur' needs 3 value"):
        read_amc(path, skeleton)


def _changed_line(before, after):
    return next(
        k for k, (a, b) in enumerate(zip(before.splitlines(), after.splitlines()), 1) if a != b
    )


def test_other_amc_errors(skeleton, tmp_path):
    for old, new, what in [
        ("lowerback 90 90 0", "lowerback 90 9O 0", "'9O' is not a number"),
        ("lowerback 90 90 0", "lowerbak 90 90 0", "'lowerbak' is not in the skeleton"),
        (":DEGREES", ":DEGREEZ", "unknown header"),
        ("1\nroot", "root", "expected a frame number"),
        ("ltibia -90", "lfemur 0 0 0", "'lfemur' appears twice"),
    ]:
        text = AMC.replace(old, new, 1)
        path = _write(tmp_path, "bad.amc", text)
        with _raises(path, _changed_line(AMC, text), what):
            read_amc(path, skeleton)
    path = _write(tmp_path, "empty.amc", ":FULLY-SPECIFIED\n:DEGREES\n")
    with _raises(path, 2, "no frames"):
        read_amc(path, skeleton)
    with pytest.raises(ValueError, match="skeleton"):
        read_amc(path, Skeleton(["a"], [-1], np.zeros((1, 3))))


def test_translation_and_length_dofs(tmp_path):
    text = ASF.replace("     dof rx\n     limits (-10.0 170.0)\n", "     dof rx tx l\n")
    skeleton = read_asf(_write(tmp_path, "stretch.asf", text))
    amc = "1\nroot 0 0 0 0 0 0\nlowerback 0 0 0\nlfemur 0 0 0\nltibia 0 0 0\n"
    amc += "2\nroot 0 0 0 0 0 0\nlowerback 0 0 0\nlfemur 0 0 0\nltibia 0 1.5 2\n"
    positions = read_amc(_write(tmp_path, "stretch.amc", amc), skeleton).positions()
    ankle = skeleton.bone_ends["ltibia"]
    # tx moves the shin's end 1.5 / 0.5 along x, l lengthens it by 2 / 0.5 (down)
    np.testing.assert_allclose(
        positions[1, ankle] - positions[0, ankle], _to_package([3, -4, 0]), atol=1e-12
    )
    # the foot moves with it; the knee does not
    np.testing.assert_allclose(
        positions[1, -1] - positions[0, -1], _to_package([3, -4, 0]), atol=1e-12
    )
    np.testing.assert_allclose(positions[1, 4], positions[0, 4], atol=1e-12)
