"""skgru.mocap.rotation_angle_error against values worked out by hand."""

import numpy as np
import pytest

from skgru.datasets import load_cmu_motion_prediction
from skgru.mocap import (
    euler_angle_error,
    euler_to_matrix,
    expmap_to_matrix,
    matrix_to_expmap,
    rotation_angle_error,
)


def _window(n_frames=2, n_columns=12):
    return np.zeros((n_frames, n_columns))


def test_rotations_about_one_axis_differ_by_their_angles():
    for axis in range(3):
        true = _window()
        true[:, 6 + axis] = [0.3, -0.4]
        predicted = true.copy()
        predicted[:, 6 + axis] = [0.1, 0.8]
        np.testing.assert_allclose(rotation_angle_error(predicted, true), [0.2, 1.2], atol=1e-14)


def test_the_angle_is_that_of_the_rotation_between_them_whatever_the_pose():
    # predicted = true @ R_z(0.3): the angle is 0.3 wherever the joint points.
    rng = np.random.RandomState(0)
    true = _window(4)
    true[:, 6:9] = rng.normal(size=(4, 3))
    turn = euler_to_matrix([0.0, 0.0, 0.3], "XYZ")
    predicted = true.copy()
    predicted[:, 6:9] = matrix_to_expmap(expmap_to_matrix(true[:, 6:9]) @ turn)
    np.testing.assert_allclose(rotation_angle_error(predicted, true), np.full(4, 0.3), atol=1e-12)


def test_a_small_turn_past_gimbal_lock_counts_as_small():
    # The truth turns to 1.55 about y (the middle Euler angle); the prediction
    # to 1.6, past a quarter turn, where the Euler angles change branch.
    true = _window()
    true[0, 6:9] = [0.1, 1.4, 0.1]
    true[1, 7] = 1.55
    predicted = true.copy()
    predicted[1, 7] = 1.6
    np.testing.assert_allclose(rotation_angle_error(predicted, true), [0.0, 0.05], atol=1e-12)
    # Branch (pi, pi - 1.6, pi) against (0, 1.55, 0).
    jump = np.sqrt(2 * np.pi**2 + (1.55 - (np.pi - 1.6)) ** 2)
    np.testing.assert_allclose(euler_angle_error(predicted, true), [0.0, jump], atol=1e-12)


def test_the_angle_is_at_most_half_a_turn():
    true = _window()
    true[1, 6] = 0.1
    predicted = true.copy()
    predicted[0, 6] = np.pi + 0.2  # the same rotation as -(pi - 0.2)
    predicted[1, 6] = 2 * np.pi + 0.1  # the truth's rotation, a full turn on
    np.testing.assert_allclose(
        rotation_angle_error(predicted, true), [np.pi - 0.2, 0.0], atol=1e-12
    )


def test_joints_add_as_a_euclidean_norm():
    true = _window(2, 12)
    true[1, 6] = 0.1  # both joints move in the window
    true[1, 11] = 0.1
    predicted = true.copy()
    predicted[0, 6] = 0.3
    predicted[0, 11] = -0.4
    np.testing.assert_allclose(rotation_angle_error(predicted, true), [0.5, 0.0], atol=1e-14)


def test_the_root_and_the_joints_that_do_not_move_never_count():
    true = _window(3, 15)
    true[:, 6] = [0.0, 0.1, 0.2]  # the first joint moves: counts
    true[:, 9] = 0.5  # the second is still: does not count
    true[:, 13] = [0.0, 5e-5, 0.0]  # the third moves by a std below 1e-4
    predicted = true.copy()
    predicted[:, 0:6] = 3.0  # the root's position and rotation
    predicted[:, 9] = 1.5
    predicted[:, 12] = 0.8
    predicted[2, 6] = 0.6
    np.testing.assert_allclose(rotation_angle_error(predicted, true), [0.0, 0.0, 0.4], atol=1e-14)
    # A joint that moves in the seed counts when the seed is given.
    seed = true[:2].copy()
    seed[0, 9] = 0.0
    np.testing.assert_allclose(
        rotation_angle_error(predicted, true, observed=seed), [1.0, 1.0, np.hypot(0.4, 1.0)]
    )


def test_windows_are_scored_each_on_its_own():
    first, second = _window(2), _window(2)
    first[1, 6] = 0.3  # the joint moves only in the first window
    predicted = np.stack([first, second])
    predicted[:, 0, 6] = 0.5
    err = rotation_angle_error(predicted, np.stack([first, second]))
    np.testing.assert_allclose(err, [[0.5, 0.0], [0.0, 0.0]], atol=1e-14)
    np.testing.assert_allclose(rotation_angle_error(predicted[0], first), err[0])


def test_input_checks_name_the_problem():
    ok = _window(2)
    with pytest.raises(ValueError, match="same shape"):
        rotation_angle_error(ok, _window(3))
    with pytest.raises(ValueError, match="multiple of 3"):
        rotation_angle_error(np.zeros((2, 10)), np.zeros((2, 10)))
    with pytest.raises(ValueError, match="more than 6 columns"):
        rotation_angle_error(np.zeros((2, 6)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="n_windows, n_frames, n_columns"):
        rotation_angle_error(np.zeros(12), np.zeros(12))
    with pytest.raises(ValueError, match="no frames"):
        rotation_angle_error(np.zeros((0, 12)), np.zeros((0, 12)))
    bad = ok.copy()
    bad[1, 7] = np.inf
    with pytest.raises(ValueError, match="true contains NaN or infinite"):
        rotation_angle_error(ok, bad)
    with pytest.raises(ValueError, match="observed must have the shape of true"):
        rotation_angle_error(ok, ok, observed=np.zeros((3, 9)))


@pytest.mark.slow
def test_zero_velocity_on_the_benchmark_windows(cmu_path):
    # Real windows: identical frames score 0; repeating the last seed frame
    # scores the angle of each joint's rotation since then.
    data = load_cmu_motion_prediction(cmu_path)
    windows = data.test_windows["walking"]
    truth = windows[:, 50:]
    np.testing.assert_array_equal(rotation_angle_error(truth, truth), np.zeros((8, 25)))
    still = np.repeat(windows[:, 49:50], 25, axis=1)
    err = rotation_angle_error(still, truth)
    assert err.shape == (8, 25) and np.all(err[:, -1] > 0)
    # One joint by hand: its angle from the last seed frame, frame 25 of window 0.
    R0 = expmap_to_matrix(windows[0, 49, 6:9])
    R1 = expmap_to_matrix(truth[0, 24, 6:9])
    angle = np.arccos(np.clip((np.trace(R0.T @ R1) - 1) / 2, -1, 1))
    single = _window(2, 9)
    single[:, 6:9] = truth[0, [0, 24], 6:9]
    lone = single.copy()
    lone[:, 6:9] = windows[0, 49, 6:9]
    assert rotation_angle_error(lone, single)[1] == pytest.approx(angle, abs=1e-9)
