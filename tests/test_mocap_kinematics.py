"""Tests of the skeleton and of forward kinematics, on the MIT walking data."""

import numpy as np
import pytest
from scipy.io import loadmat

from skgru.mocap import (
    MIT_JOINT_NAMES,
    Skeleton,
    expmap_to_matrix,
    forward_kinematics,
    ground_invariant_to_absolute,
)

FPS = 30.0

# bone (parent joint, child joint) -> length from the team notes, mm
BONES = {
    "femur": [("lhip", "lknee"), ("rhip", "rknee")],
    "tibia": [("lknee", "lankle"), ("rknee", "rankle")],
    "foot": [("lankle", "ltoe"), ("rankle", "rtoe")],
    "upper arm": [("lshoulder", "lelbow"), ("rshoulder", "relbow")],
    "forearm": [("lelbow", "lwrist"), ("relbow", "rwrist")],
}
LENGTHS = {"femur": 399.4, "tibia": 383.5, "foot": 178.2, "upper arm": 273.8, "forearm": 238.0}


@pytest.fixture(scope="module")
def mit(mit_path):
    data = loadmat(mit_path, squeeze_me=True, struct_as_record=False)
    motions = [np.asarray(m, dtype=np.float64) for m in np.atleast_1d(data["Motion"])]
    skeleton = Skeleton.from_mit_tree(data["skel"].tree, motions[0])
    positions = [forward_kinematics(skeleton, m) for m in motions]
    return data, motions, skeleton, positions


# --------------------------------------------------------------------------
# skeleton


def test_skeleton_from_mit_tree(mit):
    data, motions, skeleton, _ = mit
    assert skeleton.n_joints == 18
    assert skeleton.names == MIT_JOINT_NAMES
    np.testing.assert_array_equal(
        skeleton.parents, [-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 12, 9, 14, 15, 16]
    )
    np.testing.assert_allclose(skeleton.offsets[skeleton.index("lhip")], [0, 92.18, 0], atol=0.01)
    np.testing.assert_allclose(
        skeleton.offsets[skeleton.index("rshoulder")], [0, -171.96, 31.92], atol=0.01
    )
    np.testing.assert_allclose(skeleton.offsets[skeleton.index("spine")], [-50, 0, 200], atol=1e-9)
    np.testing.assert_array_equal(skeleton.offsets[0], 0.0)
    # the offsets are the same in every frame of every sequence
    for m in motions:
        per_joint = m.reshape(len(m), 18, 6)[:, 1:, 3:]
        np.testing.assert_array_equal(
            per_joint, np.broadcast_to(skeleton.offsets[1:], per_joint.shape)
        )
    assert skeleton.side == (
        ("center",) + ("left",) * 4 + ("right",) * 4 + ("center",) + ("left",) * 4 + ("right",) * 4
    )
    assert skeleton.leaves == [4, 8, 13, 17]
    # offsets given directly build the same skeleton
    same = Skeleton.from_mit_tree(data["skel"].tree, offsets=skeleton.offsets)
    assert same == skeleton
    assert "n_joints=18" in repr(skeleton)


def test_skeleton_from_plain_loadmat_records(mit, mit_path):
    plain = loadmat(mit_path)
    tree = plain["skel"]["tree"][0, 0]
    assert Skeleton.from_mit_tree(tree, plain["Motion"][0, 0]) == mit[2]


def test_channel_names(mit):
    names = mit[2].channel_names()
    assert len(names) == 108
    assert names[:6] == ["root_rx", "root_ry", "root_rz", "root_ox", "root_oy", "root_oz"]
    assert names[6] == "lhip_rx" and names[9] == "lhip_ox"
    assert names[13] == "lknee_ry"  # the knee's one degree of freedom
    assert names[105] == "rwrist_ox"
    assert len(set(names)) == 108


def test_from_mit_tree_errors(mit):
    tree = mit[0]["skel"].tree
    with pytest.raises(ValueError, match="pass the motion as `channels`"):
        Skeleton.from_mit_tree(tree)
    with pytest.raises(ValueError, match=r"shape \(n_frames, 108\)"):
        Skeleton.from_mit_tree(tree, np.zeros((3, 100)))


def test_skeleton_validation():
    with pytest.raises(ValueError, match="unique"):
        Skeleton(["a", "a"], [-1, 0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="parents first"):
        Skeleton(["a", "b", "c"], [-1, 2, 0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="root"):
        Skeleton(["a", "b"], [0, 0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        Skeleton(["a", "b"], [-1, 0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="sides"):
        Skeleton(["a", "b"], [-1, 0], np.zeros((2, 3)), sides=["center", "up"])


def test_side_inference_from_common_names():
    names = [
        "Hips",
        "LeftUpLeg",
        "LeftFoot",
        "RHipJoint",
        "RightFoot",
        "LowerBack",
        "Spine",
        "lclavicle",
        "hand_r",
        "Thumb",
    ]
    parents = [-1, 0, 1, 0, 3, 0, 5, 6, 6, 8]
    skel = Skeleton(names, parents, np.zeros((10, 3)))
    assert skel.side == (
        "center",
        "left",
        "left",
        "right",
        "right",
        "center",
        "center",
        "left",
        "right",
        "right",
    )


# --------------------------------------------------------------------------
# forward kinematics on the real data


def _joint(skeleton, name):
    return skeleton.index(name)


def test_bone_lengths_constant_and_as_documented(mit):
    _, _, skeleton, positions = mit
    for pos in positions:
        for bone, pairs in BONES.items():
            for a, b in pairs:
                length = np.linalg.norm(
                    pos[:, _joint(skeleton, a)] - pos[:, _joint(skeleton, b)], axis=1
                )
                assert np.ptp(length) < 1e-9, bone
                assert abs(length.mean() - LENGTHS[bone]) < 0.1, (bone, length.mean())


def test_upright_pelvis_height_and_floor_contact(mit):
    _, _, skeleton, positions = mit
    allpos = np.concatenate(positions)
    pelvis = allpos[:, 0, 2]
    assert abs(pelvis.mean() - 870.0) < 20.0
    toes = allpos[:, [_joint(skeleton, "ltoe"), _joint(skeleton, "rtoe")], 2]
    assert -30.0 < toes.min() < 50.0
    # z is up: the neck is above the pelvis, which is above the knees and ankles
    neck = allpos[:, _joint(skeleton, "lcollar"), 2]
    knees = allpos[:, [_joint(skeleton, "lknee"), _joint(skeleton, "rknee")], 2]
    assert np.all(neck > pelvis + 400.0)
    assert np.all(knees.max(axis=1) < pelvis)
    # each foot touches the floor during each stride: the lower toe is near it
    assert np.percentile(toes.min(axis=1), 95) < 60.0


def test_walking_speed(mit):
    _, _, _, positions = mit
    for pos in positions:
        path = np.linalg.norm(np.diff(pos[:, 0, :2], axis=0), axis=1).sum()
        speed = path / 1000.0 / ((len(pos) - 1) / FPS)
        assert 1.1 < speed < 1.3, speed


def test_forward_kinematics_matches_a_per_frame_reference(mit):
    # an independent, frame-by-frame evaluation of p_j = p_q + G_q o_j
    _, motions, skeleton, positions = mit
    absolute = ground_invariant_to_absolute(motions[1])
    for t in (0, 57, len(absolute) - 1):
        row = absolute[t].reshape(18, 6)
        G, p = [None] * 18, [None] * 18
        G[0], p[0] = expmap_to_matrix(row[0, :3]), row[0, 3:]
        for j in range(1, 18):
            q = skeleton.parents[j]
            p[j] = p[q] + G[q] @ row[j, 3:]
            G[j] = G[q] @ expmap_to_matrix(row[j, :3])
        np.testing.assert_allclose(positions[1][t], np.array(p), atol=1e-9)


def test_absolute_and_ground_invariant_inputs_agree(mit):
    _, motions, skeleton, _ = mit
    seq = motions[0][:50]
    absolute = ground_invariant_to_absolute(seq, initial_heading=1.0, initial_position=(5.0, 6.0))
    a = forward_kinematics(skeleton, absolute, ground_invariant=False)
    b = forward_kinematics(skeleton, seq, initial_heading=1.0, initial_position=(5.0, 6.0))
    np.testing.assert_allclose(a, b, atol=1e-12)
    c = forward_kinematics(skeleton, seq, offsets="skeleton")
    np.testing.assert_allclose(c, forward_kinematics(skeleton, seq), atol=1e-9)


def test_forward_kinematics_by_hand():
    skel = Skeleton(["root", "lhip", "lknee"], [-1, 0, 1], [[0, 0, 0], [0, 100, 0], [0, 0, -400]])
    frame = skel.rest_channels(1)
    frame[0, 3:6] = [1.0, 2.0, 900.0]
    frame[0, 2] = np.pi / 2  # root turned left by 90 degrees
    frame[0, 6:9] = [0.0, np.pi / 2, 0.0]  # hip turned 90 degrees about the body's y axis
    pos = forward_kinematics(skel, frame, ground_invariant=False)[0]
    np.testing.assert_allclose(pos[0], [1.0, 2.0, 900.0])
    # after the turn, body +y (left) is world -x
    np.testing.assert_allclose(pos[1], [1.0 - 100.0, 2.0, 900.0], atol=1e-12)
    # R_y(90) maps the thigh (0, 0, -400) to (-400, 0, 0) in the root frame (backwards),
    # and body -x is world -y
    np.testing.assert_allclose(pos[2], [1.0 - 100.0, 2.0 - 400.0, 900.0], atol=1e-9)


def test_forward_kinematics_bad_input(mit):
    _, motions, skeleton, _ = mit
    with pytest.raises(ValueError, match=r"shape \(n_frames, 108\)"):
        forward_kinematics(skeleton, motions[0][:, :107])
    with pytest.raises(ValueError, match=r"shape \(n_frames, 108\)"):
        forward_kinematics(skeleton, motions[0][0])
    bad = motions[0][:10].copy()
    bad[3, 13] = np.nan
    with pytest.raises(ValueError, match="frame 3, column 13 \\(lknee_ry\\)"):
        forward_kinematics(skeleton, bad)
    with pytest.raises(TypeError, match="Skeleton"):
        forward_kinematics("mit", motions[0])
    with pytest.raises(ValueError, match="offsets must be"):
        forward_kinematics(skeleton, motions[0], offsets="file")
