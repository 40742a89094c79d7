"""load_mit_walking on the real file and on files that are not this data."""

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from skgru.datasets import MIT_WALKING_SHA256, MIT_WALKING_URL, load_mit_walking
from skgru.mocap.skeleton import Skeleton


@pytest.fixture(scope="module")
def mit_contents(mit_path):
    """The file's variables, to write altered copies with savemat."""
    contents = loadmat(mit_path)
    return {k: v for k, v in contents.items() if not k.startswith("__")}


def _save(path, contents):
    savemat(path, contents)
    return path


def test_real_file_sequences(walking, mit_raw):
    assert [seq.shape for seq in walking.data] == [(438, 108), (260, 108), (3128, 108)]
    for seq, raw in zip(walking.data, mit_raw):
        assert seq.dtype == np.float64
        assert seq.flags.c_contiguous
        np.testing.assert_array_equal(seq, raw)
    assert walking.frame_rate == 30.0


def test_real_file_feature_columns(walking, readme_columns):
    assert walking.feature_columns.dtype == np.int64
    np.testing.assert_array_equal(walking.feature_columns, readme_columns)
    varying = np.flatnonzero(np.ptp(np.concatenate(walking.data), axis=0) > 0)
    np.testing.assert_array_equal(varying, walking.feature_columns)


def test_real_file_skeleton_and_names(walking):
    skeleton = walking.skeleton
    assert isinstance(skeleton, Skeleton)
    assert skeleton.n_joints == 18
    assert walking.channel_names == list(skeleton.channel_names())
    assert len(walking.channel_names) == 108
    assert len(set(walking.channel_names)) == 108
    # femur, tibia and forearm lengths of the data notes (mm)
    lengths = np.round(np.linalg.norm(np.asarray(skeleton.offsets), axis=1), 1)
    for expected in (399.4, 383.5, 238.0):
        assert expected in lengths


def test_descr_names_the_origin(walking, mit_path):
    assert MIT_WALKING_URL in walking.DESCR
    assert "Hsu" in walking.DESCR and "Taylor" in walking.DESCR
    assert MIT_WALKING_SHA256 in walking.DESCR
    assert walking.filename == str(mit_path)


def test_accepts_str_path(mit_path):
    walking = load_mit_walking(str(mit_path), check_sha256=False)
    assert len(walking.data) == 3


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist") as info:
        load_mit_walking(tmp_path / "motion.mat")
    message = str(info.value)
    assert MIT_WALKING_URL in message
    assert "load_mit_walking(" in message and "fetch_mit_walking" in message


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="is a directory"):
        load_mit_walking(tmp_path)


def test_path_of_wrong_type():
    with pytest.raises(TypeError):
        load_mit_walking(3)


def test_text_file(tmp_path):
    path = tmp_path / "motion.mat"
    path.write_text("frame,x,y\n1,2,3\n")
    with pytest.raises(ValueError, match="cannot read it as a MATLAB file") as info:
        load_mit_walking(path, check_sha256=False)
    assert MIT_WALKING_URL in str(info.value)


def test_text_file_checked_by_layout_before_checksum(tmp_path):
    path = tmp_path / "motion.mat"
    path.write_text("not a mat file")
    with pytest.raises(ValueError, match="MATLAB file"):
        load_mit_walking(path)


def test_mat_with_wrong_keys(tmp_path):
    path = _save(tmp_path / "other.mat", {"frames": np.zeros((4, 108))})
    with pytest.raises(ValueError, match=r"no variable 'Motion' \(found \['frames'\]\)"):
        load_mit_walking(path, check_sha256=False)


def test_mat_without_skeleton(tmp_path, mit_contents):
    path = _save(tmp_path / "m.mat", {"Motion": mit_contents["Motion"]})
    with pytest.raises(ValueError, match="no variable 'skel'"):
        load_mit_walking(path, check_sha256=False)


def test_motion_with_wrong_width(tmp_path, mit_contents):
    motion = mit_contents["Motion"].copy()
    motion[0, 1] = motion[0, 1][:, :100]
    path = _save(tmp_path / "m.mat", {**mit_contents, "Motion": motion})
    with pytest.raises(ValueError, match=r"sequence 1 has shape \(260, 100\)"):
        load_mit_walking(path, check_sha256=False)


def test_motion_not_a_cell(tmp_path, mit_contents):
    path = _save(tmp_path / "m.mat", {**mit_contents, "Motion": np.zeros((10, 108))})
    with pytest.raises(ValueError, match="must be a cell array"):
        load_mit_walking(path, check_sha256=False)


def test_motion_with_nan(tmp_path, mit_contents):
    motion = mit_contents["Motion"].copy()
    motion[0, 2] = motion[0, 2].copy()
    motion[0, 2][5, 7] = np.nan
    path = _save(tmp_path / "m.mat", {**mit_contents, "Motion": motion})
    with pytest.raises(ValueError, match="sequence 2 has NaN"):
        load_mit_walking(path, check_sha256=False)


def test_broken_skeleton_tree(tmp_path, mit_path):
    contents = loadmat(mit_path)
    tree = contents["skel"]["tree"][0, 0]
    tree[0, 3]["parent"] = np.array([[1.0]])  # the left ankle now hangs off the root
    contents = {k: v for k, v in contents.items() if not k.startswith("__")}
    path = _save(tmp_path / "m.mat", contents)
    with pytest.raises(ValueError, match="skeleton 'skel.tree' is unusable"):
        load_mit_walking(path, check_sha256=False)


def test_checksum_mismatch(tmp_path, mit_contents, mit_raw):
    # Same layout and values, other bytes: only the checksum can tell.
    path = _save(tmp_path / "motion.mat", mit_contents)
    with pytest.raises(ValueError, match="sha256") as info:
        load_mit_walking(path)
    message = str(info.value)
    assert MIT_WALKING_SHA256 in message
    assert MIT_WALKING_URL in message
    assert "check_sha256=False" in message

    walking = load_mit_walking(path, check_sha256=False)
    for seq, raw in zip(walking.data, mit_raw):
        np.testing.assert_array_equal(seq, raw)


@pytest.mark.parametrize("damage", ["header", "compressed"])
def test_a_damaged_file_is_a_value_error_naming_it(damage, mit_path, tmp_path):
    # scipy raises IndexError on a header cut short, zlib.error inside the data.
    data = bytearray(mit_path.read_bytes())
    if damage == "header":
        data = data[:100]
    else:
        data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "motion.mat"
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=str(bad)):
        load_mit_walking(bad, check_sha256=False)
