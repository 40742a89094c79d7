"""Tests of BVH reading and writing."""

import numpy as np
import pytest
from scipy.io import loadmat
from scipy.spatial.transform import Rotation

from skgru.mocap import (
    BVHMotion,
    Skeleton,
    expmap_to_matrix,
    forward_kinematics,
    ground_invariant_to_absolute,
    read_bvh,
    write_bvh,
)

# A small y-up arm: root with position channels (XYZ order), a shoulder in
# YXZ order, an elbow with position channels of its own (XYZ order) and a
# hand with only one rotation channel.
HAND_MADE = """\
HIERARCHY
ROOT Hips
{
  OFFSET 0.0 0.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT LeftShoulder
  {
    OFFSET 10.0 20.0 0.0
    CHANNELS 3 Yrotation Xrotation Zrotation
    JOINT LeftElbow
    {
      OFFSET 0.0 -30.0 0.0
      CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
      JOINT LeftHand
      {
        OFFSET 0 0 25
        CHANNELS 1 Zrotation
        End Site
        {
          OFFSET 0.0 0.0 5.0
        }
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.04
1 2 3   0 0 0      0 0 0     0 -30 0  0 0 0  0
1 2 3   90 0 0     0 0 0     0 -30 0  0 0 0  0
5 6 7   10 20 30   40 -50 60  1 -28 2  15 25 -35  45
"""


def _write(tmp_path, text, name="file.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _expected_positions_y_up(values):
    """Positions in the file's own axes, composed independently with scipy."""
    root_t, root_r = values[0:3], values[3:6]
    sh_r = values[6:9]
    el_t, el_r = values[9:12], values[12:15]
    # values[15], the hand's rotation, moves no joint
    G_root = Rotation.from_euler("XYZ", root_r, degrees=True).as_matrix()
    G_sh = G_root @ Rotation.from_euler("YXZ", sh_r, degrees=True).as_matrix()
    G_el = G_sh @ Rotation.from_euler("XYZ", el_r, degrees=True).as_matrix()
    p_root = np.array(root_t)
    p_sh = p_root + G_root @ [10.0, 20.0, 0.0]
    p_el = p_sh + G_sh @ el_t  # position channels replace the OFFSET
    p_hand = p_el + G_el @ [0.0, 0.0, 25.0]
    return np.array([p_root, p_sh, p_el, p_hand])


def _y_up_to_z_up(p):
    # file (x, y, z) is the package's (y, z, x)
    return p[..., [2, 0, 1]]


@pytest.fixture(scope="module")
def mit(mit_path):
    data = loadmat(mit_path, squeeze_me=True, struct_as_record=False)
    motions = [np.asarray(m, dtype=np.float64) for m in np.atleast_1d(data["Motion"])]
    return Skeleton.from_mit_tree(data["skel"].tree, motions[0]), motions


# --------------------------------------------------------------------------
# round trips


def test_mit_walk_round_trip(mit, tmp_path):
    skeleton, motions = mit
    seq = motions[0]
    path = tmp_path / "walk.bvh"
    write_bvh(path, skeleton, seq, 30.0, ground_invariant=True)
    back = read_bvh(path)
    assert isinstance(back, BVHMotion)
    assert back.skeleton.names == skeleton.names
    np.testing.assert_array_equal(back.skeleton.parents, skeleton.parents)
    np.testing.assert_allclose(back.skeleton.offsets, skeleton.offsets, atol=1e-6)
    assert back.frame_rate == pytest.approx(30.0, rel=1e-12)
    assert back.n_frames == len(seq)
    assert back.rotation_orders == ("ZXY",) * 18

    expected = forward_kinematics(skeleton, seq)
    assert np.abs(back.positions() - expected).max() <= 1e-6
    # the leaf rotations (toes, wrists), which move no joint, survive as well
    absolute = ground_invariant_to_absolute(seq)
    for j in skeleton.leaves:
        cols = slice(6 * j, 6 * j + 3)
        np.testing.assert_allclose(
            expmap_to_matrix(back.channels[:, cols]), expmap_to_matrix(absolute[:, cols]), atol=1e-9
        )
    # z up comes back as z up: the pelvis is ~870 mm above the floor
    assert abs(back.positions()[:, 0, 2].mean() - 870) < 20


@pytest.mark.parametrize("order", ["XYZ", "YXZ", "ZYX"])
@pytest.mark.parametrize("up_axis", ["y", "z"])
def test_write_read_orders_and_axes(mit, tmp_path, order, up_axis):
    skeleton, motions = mit
    seq = motions[1][:40]
    path = tmp_path / f"walk_{order}_{up_axis}.bvh"
    write_bvh(
        path,
        skeleton,
        seq,
        30.0,
        ground_invariant=True,
        order=order,
        up_axis=up_axis,
        initial_heading=0.5,
        initial_position=(100.0, -50.0),
    )
    back = read_bvh(path, up_axis=up_axis)
    assert back.rotation_orders == (order,) * 18
    expected = forward_kinematics(
        skeleton, seq, initial_heading=0.5, initial_position=(100.0, -50.0)
    )
    assert np.abs(back.positions() - expected).max() <= 1e-6
    # writing the read motion again changes nothing
    again = tmp_path / "again.bvh"
    back.write(again)
    assert np.abs(read_bvh(again, up_axis=up_axis).positions() - expected).max() <= 1e-6


def test_y_up_file_layout(mit, tmp_path):
    skeleton, motions = mit
    path = tmp_path / "walk.bvh"
    write_bvh(path, skeleton, motions[0][:5], 30.0, ground_invariant=True)
    lines = path.read_text().splitlines()
    # the thigh hangs along -y (down) in a y-up file; the foot points along +z (forward)
    knee = lines.index("    JOINT lknee")
    assert lines[knee + 2].split()[:4] == ["OFFSET", "0.000000000", "-399.429687500", "0.000000000"]
    frame0 = np.array(lines[lines.index("Frame Time: 0.0333333333333333") + 1].split(), dtype=float)
    assert 800 < frame0[1] < 950  # the root's file y is its height


# --------------------------------------------------------------------------
# reading files made by hand


def test_hand_made_file_positions(tmp_path):
    motion = read_bvh(_write(tmp_path, HAND_MADE))
    assert motion.skeleton.names == ("Hips", "LeftShoulder", "LeftElbow", "LeftHand")
    np.testing.assert_array_equal(motion.skeleton.parents, [-1, 0, 1, 2])
    assert motion.skeleton.side == ("center", "left", "left", "left")
    assert motion.frame_time == 0.04 and motion.frame_rate == pytest.approx(25.0)
    assert motion.rotation_orders == ("XYZ", "YXZ", "XYZ", "ZXY")
    assert motion.channel_specs[3] == ("Zrotation",)
    skeleton, channels, frame_time = motion
    assert skeleton is motion.skeleton and channels.shape == (3, 24) and frame_time == 0.04
    np.testing.assert_allclose(motion.end_sites[3], [5.0, 0.0, 0.0])  # file +z is forward x
    np.testing.assert_allclose(motion.skeleton.offsets[1], [0.0, 10.0, 20.0])

    values = np.loadtxt(HAND_MADE.splitlines()[-3:])
    got = motion.positions()
    for t in range(3):
        expected = _y_up_to_z_up(_expected_positions_y_up(values[t]))
        np.testing.assert_allclose(got[t], expected, atol=1e-9)


def test_hand_made_positions_computed_by_hand(tmp_path):
    motion = read_bvh(_write(tmp_path, HAND_MADE), up_axis="y")
    # frame 1: root at file (1, 2, 3), turned +90 degrees about file x, which sends
    # file +y to +z: the shoulder offset (10, 20, 0) lands at (11, 2, 23) and the
    # elbow (0, -30, 0) below it at (11, 2, -7); the hand (0, 0, 25) at (11, -23, -7).
    expected_file = np.array([[1, 2, 3], [11, 2, 23], [11, 2, -7], [11, -23, -7]], dtype=float)
    np.testing.assert_allclose(motion.positions()[1], _y_up_to_z_up(expected_file), atol=1e-9)
    # read as z up, the same numbers are the package's coordinates
    as_z = read_bvh(_write(tmp_path, HAND_MADE, "z.bvh"), up_axis="z")
    np.testing.assert_allclose(as_z.positions()[1], expected_file, atol=1e-9)


def test_hand_made_round_trip_keeps_joint_translations(tmp_path):
    motion = read_bvh(_write(tmp_path, HAND_MADE))
    out = tmp_path / "out.bvh"
    motion.write(out)
    back = read_bvh(out)
    np.testing.assert_allclose(back.positions(), motion.positions(), atol=1e-6)
    # the elbow moves relative to its parent, so it keeps its position channels;
    # the shoulder does not
    assert back.channel_specs[2][:3] == ("Xposition", "Yposition", "Zposition")
    assert back.channel_specs[1] == ("Yrotation", "Xrotation", "Zrotation")
    np.testing.assert_allclose(back.end_sites[3], motion.end_sites[3], atol=1e-9)


def test_flexible_whitespace_and_case(tmp_path):
    text = HAND_MADE.replace("CHANNELS 1 Zrotation", "CHANNELS 1 zrotation").replace("{\n", "{\n\n")
    text = text.replace("\n1 2 3   0", "\n\t1 2 3   0")
    motion = read_bvh(_write(tmp_path, text))
    assert motion.n_frames == 3


# --------------------------------------------------------------------------
# malformed files


def _line_of(text, needle):
    return text.splitlines().index(needle) + 1


def test_missing_motion_section(tmp_path):
    text = HAND_MADE.split("MOTION")[0]
    with pytest.raises(ValueError, match=r"line \d+: .*MOTION"):
        read_bvh(_write(tmp_path, text))


def test_wrong_number_of_values_on_a_frame_line(tmp_path):
    lines = HAND_MADE.splitlines()
    lines[-2] = lines[-2] + " 7"
    bad_line = len(lines) - 1
    with pytest.raises(ValueError, match=rf"line {bad_line}: expected 16 values .*found 17"):
        read_bvh(_write(tmp_path, "\n".join(lines) + "\n"))


def test_non_numeric_value(tmp_path):
    lines = HAND_MADE.splitlines()
    lines[-1] = lines[-1].replace("-50", "-5O")
    with pytest.raises(ValueError, match=rf"line {len(lines)}: '-5O' is not a number"):
        read_bvh(_write(tmp_path, "\n".join(lines) + "\n"))


def test_unknown_channel_name(tmp_path):
    text = HAND_MADE.replace("CHANNELS 1 Zrotation", "CHANNELS 1 Wrotation")
    line = _line_of(text, "        CHANNELS 1 Wrotation")
    with pytest.raises(ValueError, match=rf"line {line}: unknown channel 'Wrotation'"):
        read_bvh(_write(tmp_path, text))


def test_frame_count_mismatch(tmp_path):
    text = HAND_MADE.replace("Frames: 3", "Frames: 4")
    with pytest.raises(ValueError, match=r"line \d+: 'Frames: 4' was declared but the file has 3"):
        read_bvh(_write(tmp_path, text))


def test_bad_hierarchy(tmp_path):
    text = HAND_MADE.replace("      OFFSET 0.0 -30.0 0.0", "      OFFSET 0.0 abc 0.0")
    line = _line_of(text, "      OFFSET 0.0 abc 0.0")
    with pytest.raises(ValueError, match=rf"line {line}: expected a number"):
        read_bvh(_write(tmp_path, text))
    with pytest.raises(ValueError, match="line 1: a BVH file starts with HIERARCHY"):
        read_bvh(_write(tmp_path, "HIERARCY\n" + HAND_MADE.split("\n", 1)[1]))
    text = HAND_MADE.replace("Frame Time: 0.04", "Frame Time: soon")
    with pytest.raises(
        ValueError, match=rf"line {_line_of(text, 'Frame Time: soon')}: expected 'Frame Time"
    ):
        read_bvh(_write(tmp_path, text))


@pytest.mark.parametrize("ending", ["MOTION\n", "MOTION", "MOTION\n\n  \n", "MOTION\nFrames: 3\n"])
def test_a_file_cut_after_motion_names_a_line_it_has(tmp_path, ending):
    text = HAND_MADE.split("MOTION")[0] + ending
    last = len(text.splitlines())
    motion_line = _line_of(text, "MOTION")
    expected = last if "Frames" in ending else motion_line
    with pytest.raises(ValueError, match=rf"line {expected}: the MOTION section needs 'Frames:'"):
        read_bvh(_write(tmp_path, text))


def test_write_bad_input(mit, tmp_path):
    skeleton, motions = mit
    with pytest.raises(TypeError, match="ground_invariant"):
        write_bvh(tmp_path / "x.bvh", skeleton, motions[0], 30.0)
    with pytest.raises(ValueError, match="Tait-Bryan|one of"):
        write_bvh(
            tmp_path / "x.bvh", skeleton, motions[0], 30.0, ground_invariant=True, order="XYX"
        )
    with pytest.raises(ValueError, match="frame_rate"):
        write_bvh(tmp_path / "x.bvh", skeleton, motions[0], 0.0, ground_invariant=True)
    with pytest.raises(ValueError, match="up_axis"):
        write_bvh(
            tmp_path / "x.bvh", skeleton, motions[0], 30.0, ground_invariant=True, up_axis="x"
        )
    with pytest.raises(ValueError, match=r"shape \(n_frames, 108\)"):
        write_bvh(tmp_path / "x.bvh", skeleton, motions[0][:, :49], 30.0, ground_invariant=True)
    # Finite channels whose positions overflow once integrated: refused,
    # and no file written.
    huge = motions[0][:3].copy()
    huge[:, 3] = 1.5e308  # the root's forward step, u
    with pytest.raises(ValueError, match="frame 2 are too large to write as BVH"):
        write_bvh(tmp_path / "huge.bvh", skeleton, huge, 30.0, ground_invariant=True)
    assert not (tmp_path / "huge.bvh").exists()


def test_errors_name_the_file(tmp_path):
    path = _write(tmp_path, HAND_MADE.replace("Frames: 3", "Frames: 0"), "empty.bvh")
    with pytest.raises(
        ValueError, match=rf"^{path}, line {_line_of(HAND_MADE, 'Frames: 3')}: .*no frames"
    ):
        read_bvh(path)
    text = HAND_MADE.replace("JOINT LeftHand", "JOINT LeftShoulder")
    path = _write(tmp_path, text, "twice.bvh")
    with pytest.raises(
        ValueError,
        match=rf"twice.bvh, line {_line_of(text, '      JOINT LeftShoulder')}: "
        "a second joint named 'LeftShoulder'",
    ):
        read_bvh(path)
    path = tmp_path / "binary.bvh"
    path.write_bytes(b"HIERARCHY\nROOT \xff\xfe\n")
    with pytest.raises(ValueError, match=r"binary.bvh, line 2: byte 0xff is not UTF-8"):
        read_bvh(path)


def test_units_and_names_with_spaces(tmp_path):
    motion = read_bvh(_write(tmp_path, HAND_MADE), units="cm")
    assert motion.units == motion.skeleton.units == "cm"
    spaced = HAND_MADE.replace("JOINT LeftElbow", "JOINT Left Elbow")
    motion = read_bvh(_write(tmp_path, spaced, "spaced.bvh"))
    assert motion.skeleton.names[2] == "Left Elbow"
    motion.write(tmp_path / "again.bvh")
    assert read_bvh(tmp_path / "again.bvh").skeleton.names == motion.skeleton.names


def test_parameter_checks(mit, tmp_path):
    skeleton, motions = mit
    path = tmp_path / "x.bvh"
    with pytest.raises(ValueError, match="'decimals' parameter of write_bvh"):
        write_bvh(path, skeleton, motions[0], 30.0, ground_invariant=True, decimals=-1)
    with pytest.raises(TypeError, match="'frame_rate' parameter of write_bvh"):
        write_bvh(path, skeleton, motions[0], "fast", ground_invariant=True)
    with pytest.raises(TypeError, match="'skeleton' parameter of write_bvh"):
        write_bvh(path, "skeleton", motions[0], 30.0, ground_invariant=True)
    with pytest.raises(ValueError, match="'up_axis' parameter of read_bvh"):
        read_bvh(path, up_axis="x")
    bad = Skeleton(["a b", "c\td"], [-1, 0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"single spaces.*\['c\\td'\]"):
        write_bvh(path, bad, bad.rest_channels(2), 30.0, ground_invariant=False)


def test_end_sites_must_be_three_finite_numbers(tmp_path):
    skeleton = Skeleton(["root", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -40]])
    channels = skeleton.rest_channels(3)
    path = tmp_path / "tip.bvh"
    for bad in ([np.nan, 0, 0], [np.inf, 0, 0], [1.0, 2.0], "far"):
        with pytest.raises(ValueError, match=r"end_sites\[1\] must be 3 finite numbers"):
            write_bvh(path, skeleton, channels, 30.0, ground_invariant=False, end_sites={1: bad})
        assert not path.exists()
    write_bvh(path, skeleton, channels, 30.0, ground_invariant=False, end_sites={1: [0, 0, -5]})
    np.testing.assert_allclose(read_bvh(path).end_sites[1], [0, 0, -5], atol=1e-9)


def test_a_skeleton_not_depth_first_is_written_and_read_back_depth_first(tmp_path):
    # Parents first but not depth first: "b" comes before "a"'s child.
    skeleton = Skeleton(
        ["root", "a", "b", "a_child"],
        [-1, 0, 0, 1],
        [[0, 0, 0], [0, 10, 0], [0, -10, 0], [0, 0, -30]],
    )
    rng = np.random.default_rng(0)
    channels = skeleton.rest_channels(5)
    channels[:, [0, 1, 2, 6, 7, 12, 18]] = rng.uniform(-0.5, 0.5, size=(5, 7))
    channels[:, 3:6] = rng.normal(size=(5, 3))
    write_bvh(tmp_path / "order.bvh", skeleton, channels, 30.0, ground_invariant=False)
    back = read_bvh(tmp_path / "order.bvh")
    assert back.skeleton.names == ("root", "a", "a_child", "b")
    depth_first = [0, 1, 3, 2]
    columns = np.concatenate([np.arange(6 * j, 6 * j + 6) for j in depth_first])
    np.testing.assert_allclose(back.channels, channels[:, columns], atol=1e-7)
    np.testing.assert_allclose(
        back.positions(),
        forward_kinematics(skeleton, channels, ground_invariant=False)[:, depth_first],
        atol=1e-6,
    )
