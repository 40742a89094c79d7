"""Tests of the ground-invariant root transform and the rotation conversions."""

import numpy as np
import pytest

from skgru.mocap import (
    EULER_ORDERS,
    absolute_to_ground_invariant,
    euler_to_matrix,
    expmap_to_matrix,
    ground_invariant_to_absolute,
    matrix_to_euler,
    matrix_to_expmap,
)


def _random_axes(rng, n):
    axes = rng.normal(size=(n, 3))
    return axes / np.linalg.norm(axes, axis=1, keepdims=True)


def _turn_about_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------
# the MIT file


def test_mit_root_round_trip(mit_raw):
    for k, seq in enumerate(mit_raw):
        absolute = ground_invariant_to_absolute(seq)
        back = absolute_to_ground_invariant(absolute)
        # every frame but the last one's (dpsi, u, v), which are copies
        err_body = np.abs(back[:-1, :6] - seq[:-1, :6]).max()
        err_last = np.abs(back[-1, [0, 1, 5]] - seq[-1, [0, 1, 5]]).max()
        assert err_body <= 1e-9, (k, err_body)
        assert err_last <= 1e-9, (k, err_last)
        # the copy rule: the file repeats frame T-2 in the last frame, as we do
        np.testing.assert_array_equal(back[-1, 2:5], back[-2, 2:5])
        assert np.abs(back[-1, 2:5] - seq[-1, 2:5]).max() <= 1e-9
        # other columns are untouched
        np.testing.assert_array_equal(back[:, 6:], seq[:, 6:])
        np.testing.assert_array_equal(absolute[:, 6:], seq[:, 6:])


def test_mit_root_is_upright_and_at_walking_height(mit_raw):
    absolute = ground_invariant_to_absolute(mit_raw[2])
    up = expmap_to_matrix(absolute[:, 0:3])[:, :, 2]
    # the pelvis's up axis stays within ~25 degrees of vertical while walking
    assert up[:, 2].min() > np.cos(np.deg2rad(25))
    np.testing.assert_array_equal(absolute[:, 5], mit_raw[2][:, 5])


def test_ground_invariance_under_floor_rotation_and_shift(mit_raw):
    rng = np.random.default_rng(0)
    absolute = ground_invariant_to_absolute(
        mit_raw[0], initial_heading=0.3, initial_position=(10.0, -20.0)
    )
    reference = absolute_to_ground_invariant(absolute)
    for angle in rng.uniform(-np.pi, np.pi, size=3):
        turn = _turn_about_z(angle)
        shift = rng.uniform(-5000, 5000, size=2)
        moved = absolute.copy()
        moved[:, 0:3] = matrix_to_expmap(turn @ expmap_to_matrix(absolute[:, 0:3]))
        moved[:, 3:6] = absolute[:, 3:6] @ turn.T
        moved[:, 3:5] += shift
        features = absolute_to_ground_invariant(moved)
        assert np.abs(features[:, :6] - reference[:, :6]).max() <= 1e-9


def test_initial_conditions_place_the_walk(mit_raw):
    seq = mit_raw[1]
    base = ground_invariant_to_absolute(seq)
    moved = ground_invariant_to_absolute(
        seq, initial_heading=np.pi / 2, initial_position=(100.0, 200.0)
    )
    np.testing.assert_allclose(moved[0, 3:5], [100.0, 200.0])
    # a quarter turn to the left maps (x, y) to (-y, x)
    expected = base[:, 3:5] @ _turn_about_z(np.pi / 2)[:2, :2].T + [100.0, 200.0]
    np.testing.assert_allclose(moved[:, 3:5], expected, atol=1e-8)


def test_synthetic_walk_in_a_circle():
    # a body walking counter-clockwise on a circle, leaning forward a little
    n, radius, lean = 200, 2000.0, 0.1
    psi = np.linspace(0.0, 1.5 * np.pi, n)
    frames = np.zeros((n, 12))
    R = np.stack([_turn_about_z(p) for p in psi])
    tilt = expmap_to_matrix(np.array([0.0, lean, 0.0]))
    frames[:, 0:3] = matrix_to_expmap(R @ tilt)
    frames[:, 3] = radius * np.sin(psi)
    frames[:, 4] = radius * (1.0 - np.cos(psi))
    frames[:, 5] = 900.0
    frames[:, 6:] = np.arange(6.0)
    features = absolute_to_ground_invariant(frames)
    np.testing.assert_allclose(features[:, 0], np.pi / 2 - lean, atol=1e-12)
    np.testing.assert_allclose(features[:, 1], np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(features[:, 2], psi[1] - psi[0], atol=1e-12)
    assert np.all(features[:, 3] > 0)  # forward
    assert np.all(features[:, 4] < 0)  # turning left means stepping left of the heading
    back = ground_invariant_to_absolute(features)
    np.testing.assert_allclose(back[:, 3:6], frames[:, 3:6], atol=1e-6)
    np.testing.assert_allclose(expmap_to_matrix(back[:, 0:3]), R @ tilt, atol=1e-12)


def test_root_transform_bad_input():
    with pytest.raises(ValueError, match="at least 2 frame"):
        absolute_to_ground_invariant(np.zeros((1, 6)))
    with pytest.raises(ValueError, match="at least 6 columns"):
        absolute_to_ground_invariant(np.zeros((5, 5)))
    with pytest.raises(ValueError, match="2-D"):
        ground_invariant_to_absolute(np.zeros(6))
    bad = np.zeros((4, 6))
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match="first bad frame: 2"):
        ground_invariant_to_absolute(bad)
    with pytest.raises(ValueError, match="initial_position"):
        ground_invariant_to_absolute(np.zeros((3, 6)), initial_position=(1.0,))
    with pytest.raises(TypeError, match="numeric"):
        absolute_to_ground_invariant(np.array([["a"] * 6] * 2))
    # Finite positions whose steps overflow.
    far = np.zeros((3, 6))
    far[:, 3] = [1.7e308, -1.7e308, 0.0]
    with pytest.raises(ValueError, match="too large for the step from frame 0 to 1"):
        absolute_to_ground_invariant(far)


# --------------------------------------------------------------------------
# rotations


def test_expmap_matches_rodrigues_by_hand():
    R = expmap_to_matrix([0.0, 0.0, np.pi / 2])
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_array_equal(expmap_to_matrix(np.zeros(3)), np.eye(3))
    assert expmap_to_matrix(np.zeros((4, 5, 3))).shape == (4, 5, 3, 3)


@pytest.mark.parametrize(
    "angle", [0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.5, 2.0, np.pi - 1e-3, np.pi - 1e-7, np.pi - 1e-10]
)
def test_expmap_round_trip(angle):
    rng = np.random.default_rng(1)
    r = _random_axes(rng, 200) * angle
    R = expmap_to_matrix(r)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    back = matrix_to_expmap(R)
    assert np.abs(back - r).max() <= 1e-12


def test_expmap_round_trip_at_pi():
    rng = np.random.default_rng(2)
    r = _random_axes(rng, 200) * np.pi
    back = matrix_to_expmap(expmap_to_matrix(r))
    # r and -r are the same half turn
    err = np.minimum(np.abs(back - r).max(axis=1), np.abs(back + r).max(axis=1))
    assert err.max() <= 1e-12
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), np.pi, atol=1e-12)


def test_matrix_to_expmap_of_random_rotations():
    rng = np.random.default_rng(3)
    r = rng.normal(size=(500, 3)) * 2.0
    R = expmap_to_matrix(r)
    back = matrix_to_expmap(R)
    assert np.linalg.norm(back, axis=1).max() <= np.pi + 1e-12
    np.testing.assert_allclose(expmap_to_matrix(back), R, atol=1e-13)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_round_trip(order):
    rng = np.random.default_rng(4)
    angles = rng.uniform(-180.0, 180.0, size=(300, 3))
    angles[:, 1] /= 2.0  # the middle angle lives in [-90, 90]
    R = euler_to_matrix(angles, order, degrees=True)
    np.testing.assert_allclose(matrix_to_euler(R, order, degrees=True), angles, atol=1e-9)
    # composition in the named order, each factor a rotation about one axis
    first = expmap_to_matrix(np.eye(3)["XYZ".index(order[0])] * np.deg2rad(angles[:, :1]))
    second = expmap_to_matrix(np.eye(3)["XYZ".index(order[1])] * np.deg2rad(angles[:, 1:2]))
    third = expmap_to_matrix(np.eye(3)["XYZ".index(order[2])] * np.deg2rad(angles[:, 2:]))
    np.testing.assert_allclose(R, first @ second @ third, atol=1e-13)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_at_gimbal_lock_rebuilds_the_matrix(order):
    rng = np.random.default_rng(5)
    angles = rng.uniform(-np.pi, np.pi, size=(50, 3))
    angles[:25, 1] = np.pi / 2
    angles[25:, 1] = -np.pi / 2 + 1e-9
    R = euler_to_matrix(angles, order)
    back = matrix_to_euler(R, order)
    np.testing.assert_allclose(euler_to_matrix(back, order), R, atol=1e-12)
    assert np.all(np.abs(back[:, 1]) <= np.pi / 2)


def test_euler_bad_order():
    with pytest.raises(ValueError, match="Tait-Bryan"):
        euler_to_matrix(np.zeros(3), "XYX")
    with pytest.raises(ValueError, match="trailing shape"):
        matrix_to_euler(np.eye(2), "XYZ")


def test_rotation_conversions_refuse_values_that_are_not_finite():
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="r contains NaN or infinite values"):
            expmap_to_matrix([0.0, bad, 0.0])
        with pytest.raises(ValueError, match="contains NaN or infinite values"):
            matrix_to_expmap(np.full((3, 3), bad))
        with pytest.raises(ValueError, match="contains NaN or infinite values"):
            euler_to_matrix([bad, 0.0, 0.0])
        with pytest.raises(ValueError, match="contains NaN or infinite values"):
            matrix_to_euler(np.full((3, 3), bad))


@pytest.mark.parametrize("angle", [1e160, 1e200, 1e300])
def test_an_exponential_map_of_a_huge_angle_is_still_a_rotation(angle):
    # Its angle squared overflowed, which gave a matrix of NaN.
    axis = np.array([0.6, 0.0, 0.8])
    R = expmap_to_matrix(angle * axis)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R @ axis, axis, atol=1e-12)  # about its own axis
