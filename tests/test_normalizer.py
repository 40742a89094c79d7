"""MocapNormalizer: the MIT preprocessing, structures, root transform, sklearn API."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from skgru.mocap import expmap_to_matrix, ground_invariant_to_absolute, matrix_to_expmap
from skgru.preprocessing import MocapNormalizer


@pytest.fixture(scope="module")
def fitted(walking):
    return MocapNormalizer().fit(walking.data)


def _max_error(a, b):
    return max(float(np.max(np.abs(x - y))) for x, y in zip(a, b))


# ---------------------------------------------------------------- real file


def test_real_file_keeps_the_49_columns(fitted, readme_columns):
    np.testing.assert_array_equal(fitted.feature_columns_, readme_columns)
    assert fitted.n_features_out_ == 49
    assert fitted.n_features_in_ == 108
    assert fitted.n_frames_seen_ == 3826
    np.testing.assert_array_equal(
        fitted.constant_columns_, np.setdiff1d(np.arange(108), readme_columns)
    )


def test_real_file_z_scores(fitted, walking, readme_columns):
    Z = np.concatenate(fitted.transform(walking.data))
    assert Z.shape == (3826, 49)
    np.testing.assert_allclose(Z.mean(axis=0), 0.0, atol=1e-10)
    np.testing.assert_allclose(Z.std(axis=0), 1.0, rtol=1e-10)
    frames = np.concatenate(walking.data)[:, readme_columns]
    np.testing.assert_allclose(fitted.mean_, frames.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(fitted.scale_, frames.std(axis=0), rtol=1e-12)


def test_real_file_round_trip(fitted, walking):
    back = fitted.inverse_transform(fitted.transform(walking.data))
    assert [b.shape for b in back] == [(438, 108), (260, 108), (3128, 108)]
    assert _max_error(back, walking.data) <= 1e-9
    # The constant channels come back exactly.
    for b, x in zip(back, walking.data):
        constant = fitted.constant_columns_
        np.testing.assert_array_equal(b[:, constant], x[:, constant])


def test_feature_names_are_the_kept_channels(fitted, walking, readme_columns):
    names = fitted.get_feature_names_out(walking.channel_names)
    assert list(names) == [walking.channel_names[c] for c in readme_columns]
    assert names[0] == "root_rx"
    default = fitted.get_feature_names_out()
    assert list(default) == [f"x{c}" for c in readme_columns]


# ---------------------------------------------------------------- structures


def test_2d_equals_per_frame(fitted, walking):
    frames = np.concatenate(walking.data)
    flat = MocapNormalizer().fit(frames)
    np.testing.assert_array_equal(flat.feature_columns_, fitted.feature_columns_)
    np.testing.assert_allclose(flat.mean_, fitted.mean_, rtol=1e-12)
    np.testing.assert_allclose(flat.scale_, fitted.scale_, rtol=1e-12)
    Z = flat.transform(frames)
    assert Z.shape == (3826, 49)
    np.testing.assert_allclose(Z, np.concatenate(fitted.transform(walking.data)), atol=1e-12)
    back = flat.inverse_transform(Z)
    assert back.shape == (3826, 108)
    assert np.max(np.abs(back - frames)) <= 1e-9


def test_3d_structure(walking):
    X = np.stack([seq[:200] for seq in walking.data])
    norm = MocapNormalizer().fit(X)
    Z = norm.transform(X)
    assert isinstance(Z, np.ndarray) and Z.shape == (3, 200, 49)
    back = norm.inverse_transform(Z)
    assert back.shape == X.shape
    assert np.max(np.abs(back - X)) <= 1e-9
    # A 3D array and the list of its sequences are the same data.
    as_list = MocapNormalizer().fit(list(X))
    np.testing.assert_allclose(as_list.mean_, norm.mean_, rtol=1e-12)


def test_list_padding_is_not_counted():
    rng = np.random.RandomState(0)
    seqs = [rng.normal(loc=5.0, size=(n, 4)) for n in (3, 17, 9)]
    norm = MocapNormalizer().fit(seqs)
    frames = np.concatenate(seqs)
    np.testing.assert_allclose(norm.mean_, frames.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(norm.scale_, frames.std(axis=0), rtol=1e-12)
    assert norm.n_frames_seen_ == 29
    Z = norm.transform(seqs)
    assert isinstance(Z, list) and [z.shape for z in Z] == [(3, 4), (17, 4), (9, 4)]
    back = norm.inverse_transform(Z)
    assert isinstance(back, list)
    assert _max_error(back, seqs) <= 1e-12


# The file's root is ground-invariant already, not upright: fit warns so.
@pytest.mark.filterwarnings("ignore:root_transform=True:UserWarning")
def test_input_is_not_modified(walking):
    X = np.stack([seq[:50] for seq in walking.data])
    before = X.copy()
    norm = MocapNormalizer(root_transform=True).fit(X)
    norm.inverse_transform(norm.transform(X))
    np.testing.assert_array_equal(X, before)


@pytest.mark.parametrize("kind", ["2d", "3d", "list"])
def test_float32_is_preserved(kind):
    rng = np.random.RandomState(1)
    X64 = rng.normal(size=(4, 30, 5))
    X64[:, :, 2] = 3.0
    X = X64.astype(np.float32)
    if kind == "2d":
        X = X.reshape(-1, 5)
    elif kind == "list":
        X = [X[0, :10], X[1], X[2, :25]]
    norm = MocapNormalizer().fit(X)
    Z = norm.transform(X)
    back = norm.inverse_transform(Z)
    for out in (Z, back):
        for part in out if kind == "list" else [out]:
            assert part.dtype == np.float32
    # The statistics are accumulated in float64.
    assert norm.mean_.dtype == np.float64
    assert _max_error(back if kind == "list" else [back], X if kind == "list" else [X]) < 1e-5


def test_drop_constant_false_keeps_every_channel(fitted, walking, readme_columns):
    norm = MocapNormalizer(drop_constant=False).fit(walking.data)
    np.testing.assert_array_equal(norm.feature_columns_, np.arange(108))
    assert norm.constant_columns_.size == 0
    constant = np.setdiff1d(np.arange(108), readme_columns)
    np.testing.assert_array_equal(norm.scale_[constant], 1.0)
    Z = np.concatenate(norm.transform(walking.data))
    np.testing.assert_allclose(Z[:, constant], 0.0, atol=1e-12)
    expected = np.concatenate(fitted.transform(walking.data))
    np.testing.assert_allclose(Z[:, readme_columns], expected, atol=1e-12)
    assert _max_error(norm.inverse_transform(norm.transform(walking.data)), walking.data) <= 1e-9


def test_constant_tolerance():
    rng = np.random.RandomState(2)
    X = rng.normal(size=(40, 3))
    X[:, 1] = 250.0 + 1e-12 * rng.normal(size=40)  # rounding-level wobble
    assert MocapNormalizer().fit(X).constant_columns_.tolist() == [1]
    assert MocapNormalizer(constant_tol=0.0).fit(X).constant_columns_.tolist() == []


def test_a_channel_constant_in_fit_that_moves_at_transform_is_warned_of():
    # transform drops it and inverse_transform gives back the fitted value: a
    # straight training walk would give back a turning test walk straight.
    import warnings

    rng = np.random.RandomState(3)
    train, test = rng.normal(size=(30, 3)), rng.normal(size=(10, 3))
    train[:, 1] = 7.0
    norm = MocapNormalizer().fit(train)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        norm.transform(train)
        norm.fit_transform(train)
        test[:, 1] = 7.0 + 1e-13  # within the tolerance
        norm.transform(test)
    test[3, 1] = 9.5
    with pytest.warns(
        UserWarning,
        match=r"1 channel\(s\) that were constant in fit vary .*columns 1, by up to 2.5",
    ):
        Z = norm.transform(test)
    assert norm.inverse_transform(Z)[3, 1] == 7.0


def test_a_list_of_dataframes_has_its_names_checked_both_ways():
    pd = pytest.importorskip("pandas")
    import warnings

    rng = np.random.RandomState(4)
    frames = [pd.DataFrame(rng.normal(size=(n, 3)), columns=["a", "b", "c"]) for n in (8, 5)]
    frames[0]["b"] = frames[1]["b"] = 2.0  # constant: dropped
    norm = MocapNormalizer().fit(frames)
    out = list(norm.get_feature_names_out())
    assert out == ["a", "c"]
    Z = [pd.DataFrame(z, columns=out) for z in norm.transform(frames)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = norm.inverse_transform(Z)
    np.testing.assert_allclose(back[1], frames[1].to_numpy())
    with pytest.raises(ValueError, match="same order as they were in fit"):
        norm.inverse_transform([z[["c", "a"]] for z in Z])
    with pytest.raises(ValueError, match="same order as they were in fit"):
        norm.transform([f[["c", "b", "a"]] for f in frames])


def test_every_channel_constant_raises():
    with pytest.raises(ValueError, match="Every one of the 3 channels is constant"):
        MocapNormalizer().fit(np.ones((5, 3)))
    with pytest.raises(ValueError, match="1 sample"):
        MocapNormalizer().fit(np.arange(4.0)[None])
    # Keeping them is always possible.
    Z = MocapNormalizer(drop_constant=False).fit_transform(np.ones((5, 3)))
    np.testing.assert_array_equal(Z, 0.0)


def test_set_output_pandas_2d_only(fitted, walking):
    pd = pytest.importorskip("pandas")
    frames = np.concatenate(walking.data)[:100]
    df = pd.DataFrame(frames, columns=walking.channel_names)
    norm = clone(fitted).set_output(transform="pandas").fit(df)
    Z = norm.transform(df)
    assert isinstance(Z, pd.DataFrame)
    assert list(Z.columns) == [walking.channel_names[c] for c in norm.feature_columns_]
    back = norm.inverse_transform(Z)
    assert np.max(np.abs(back - frames)) <= 1e-9
    # Sequences have no table form: they come back as arrays.
    seqs = norm.fit_transform([seq[:40] for seq in walking.data])
    assert isinstance(seqs, list) and all(isinstance(s, np.ndarray) for s in seqs)
    cube = norm.fit_transform(np.stack([seq[:40] for seq in walking.data]))
    assert isinstance(cube, np.ndarray) and cube.ndim == 3


def test_inverse_checks_dataframe_names(walking):
    pd = pytest.importorskip("pandas")
    frames = np.concatenate(walking.data)[:100]
    df = pd.DataFrame(frames, columns=walking.channel_names)
    norm = MocapNormalizer().set_output(transform="pandas").fit(df)
    Z = norm.transform(df)
    with pytest.raises(ValueError, match="feature names"):
        norm.inverse_transform(Z.rename(columns={Z.columns[0]: "renamed"}))


# ---------------------------------------------------------------- root transform


def _turn_and_shift(channels, angle, shift):
    """The same absolute walk, rotated about the vertical and moved on the floor."""
    c, s = np.cos(angle), np.sin(angle)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = channels.copy()
    out[:, 0:3] = matrix_to_expmap(Rz @ expmap_to_matrix(channels[:, 0:3]))
    out[:, 3:6] = channels[:, 3:6] @ Rz.T
    out[:, 3:5] += shift
    return out


@pytest.fixture(scope="module")
def absolute_walks(walking):
    return [
        ground_invariant_to_absolute(
            seq, initial_heading=0.4 * i, initial_position=(100.0 * i, -50.0)
        )
        for i, seq in enumerate(walking.data)
    ]


def test_root_transform_is_ground_invariant(absolute_walks, readme_columns):
    moved = [
        _turn_and_shift(w, 1.1 + i, (1234.0, -567.0 * i)) for i, w in enumerate(absolute_walks)
    ]
    # The roots really differ.
    assert np.max(np.abs(moved[2][:, 3:5] - absolute_walks[2][:, 3:5])) > 1000.0
    norm = MocapNormalizer(root_transform=True).fit(absolute_walks)
    np.testing.assert_array_equal(norm.feature_columns_, readme_columns)
    error = _max_error(norm.transform(absolute_walks), norm.transform(moved))
    assert error <= 1e-9
    other = MocapNormalizer(root_transform=True).fit(moved)
    np.testing.assert_allclose(other.mean_, norm.mean_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(other.scale_, norm.scale_, rtol=1e-9)


def test_root_transform_matches_the_stored_file(absolute_walks, fitted, walking):
    # Making the absolute walks ground-invariant again gives the file's features.
    norm = MocapNormalizer(root_transform=True).fit(absolute_walks)
    Z = norm.transform(absolute_walks)
    assert _max_error(Z, fitted.transform(walking.data)) <= 1e-9


def test_root_transform_inverse_restores_the_absolute_walk(absolute_walks):
    walk = absolute_walks[2]
    forward = expmap_to_matrix(walk[0, 0:3])[:, 0]
    heading = float(np.arctan2(forward[1], forward[0]))
    norm = MocapNormalizer(
        root_transform=True,
        initial_heading=heading,
        initial_position=(float(walk[0, 3]), float(walk[0, 4])),
    ).fit([walk])
    back = norm.inverse_transform(norm.transform([walk]))[0]
    assert back.shape == walk.shape
    assert np.max(np.abs(back - walk)) <= 1e-9
    # 3D input gives a 3D result.
    cube = np.stack([w[:250] for w in absolute_walks])
    norm3 = MocapNormalizer(root_transform=True).fit(cube)
    assert norm3.inverse_transform(norm3.transform(cube)).shape == cube.shape


def test_root_transform_warns_of_frames_it_cannot_give_back(absolute_walks):
    import warnings

    # The real walk is upright at every frame: no warning, and it comes back.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        MocapNormalizer(root_transform=True).fit(absolute_walks)
    # A full roll about the forward axis: the frames rolled past a quarter
    # turn (the root's z axis pointing down) come back mirrored, and only they.
    n = 72
    roll = np.linspace(0.0, 2 * np.pi, n)
    rolling = np.zeros((n, 12))
    rolling[:, 0] = np.arctan2(np.sin(roll), np.cos(roll))
    rolling[:, 3], rolling[:, 5] = 5.0 * np.arange(n), 90.0
    rolling[:, 6:] = np.random.default_rng(0).normal(size=(n, 6))
    upside_down = np.cos(roll) < 1e-2
    with pytest.warns(UserWarning, match=f"in {upside_down.sum()} of {n} frames .* mirrored"):
        norm = MocapNormalizer(root_transform=True).fit([rolling])
    # New frames are warned of as the fitted ones were; fit_transform warns once.
    with pytest.warns(UserWarning, match=f"in {upside_down.sum()} of {n} frames .* mirrored"):
        Z = norm.transform([rolling])
    back = norm.inverse_transform(Z)[0]
    wrong = np.abs(expmap_to_matrix(back[:, :3]) - expmap_to_matrix(rolling[:, :3])).max(
        axis=(1, 2)
    )
    assert np.all(wrong[~upside_down] < 1e-9)
    assert np.all(wrong[upside_down & (np.cos(roll) < -0.1)] > 0.1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        MocapNormalizer(root_transform=True).fit_transform([rolling])
    assert len([w for w in caught if "mirrored" in str(w.message)]) == 1
    upright = MocapNormalizer(root_transform=True).fit(absolute_walks)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        upright.transform(absolute_walks)


def test_root_transform_refuses_2d(absolute_walks):
    frames = absolute_walks[0]
    norm = MocapNormalizer(root_transform=True)
    with pytest.raises(ValueError, match=r"needs sequences.*X\[None\].*\[X\]"):
        norm.fit(frames)
    norm.fit([frames])
    with pytest.raises(ValueError, match=r"X\[None\]"):
        norm.transform(frames)
    with pytest.raises(ValueError, match=r"X\[None\]"):
        norm.inverse_transform(norm.transform([frames])[0])
    assert norm.transform(frames[None]).shape == (1, frames.shape[0], 49)


def test_root_transform_needs_two_frames_and_six_channels(absolute_walks):
    with pytest.raises(ValueError, match="at least 2 frames; sequence 1 has 1"):
        MocapNormalizer(root_transform=True).fit([absolute_walks[0], absolute_walks[1][:1]])
    with pytest.raises(ValueError, match="at least 6 channels"):
        MocapNormalizer(root_transform=True).fit(np.random.RandomState(0).normal(size=(2, 10, 5)))


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("kind", ["2d", "3d", "list"])
def test_non_finite_values_raise(bad, kind):
    rng = np.random.RandomState(3)
    X = rng.normal(size=(3, 8, 4))
    norm = MocapNormalizer().fit(X)
    X[1, 2, 3] = bad

    def shaped(A):
        if kind == "2d":
            return A.reshape(-1, A.shape[-1])
        if kind == "list":
            return list(A)
        return A

    match = "NaN" if np.isnan(bad) else "infinity"
    for method in (MocapNormalizer().fit, norm.transform):
        with pytest.raises(ValueError, match=match):
            method(shaped(X))
    Z = rng.normal(size=(3, 8, 4))
    Z[0, 0, 0] = bad
    with pytest.raises(ValueError, match=match):
        norm.inverse_transform(shaped(Z))


@pytest.mark.parametrize("kind", ["2d", "3d", "list"])
def test_wrong_width_raises(fitted, kind):
    def shaped(n_features):
        A = np.zeros((2, 5, n_features))
        return {"2d": A[:, 0], "3d": A, "list": list(A)}[kind]

    with pytest.raises(ValueError, match="X has 100 features, but MocapNormalizer .* 108"):
        fitted.transform(shaped(100))
    with pytest.raises(ValueError, match="X has 108 features, but MocapNormalizer .* 49"):
        fitted.inverse_transform(shaped(108))


def test_not_fitted_raises():
    norm = MocapNormalizer()
    X = np.ones((4, 3))
    for method in (norm.transform, norm.inverse_transform, norm.get_feature_names_out):
        with pytest.raises(NotFittedError):
            method(X) if method is not norm.get_feature_names_out else method()


@pytest.mark.parametrize(
    "params, match",
    [
        ({"initial_position": (1.0, 2.0, 3.0)}, "initial_position must be two finite numbers"),
        ({"initial_position": (1.0, np.nan)}, "initial_position must be two finite numbers"),
        ({"initial_heading": np.inf}, "'initial_heading' parameter"),
        ({"initial_heading": np.nan}, "'initial_heading' parameter"),
        ({"constant_tol": -1.0}, "'constant_tol' parameter"),
        ({"drop_constant": "yes"}, "'drop_constant' parameter"),
    ],
)
def test_bad_parameters(params, match):
    with pytest.raises(ValueError, match=match):
        MocapNormalizer(**params).fit(np.random.RandomState(0).normal(size=(5, 3)))


def test_param_validation():
    check_param_validation("MocapNormalizer", MocapNormalizer())


# ---------------------------------------------------------------- scikit-learn


@parametrize_with_checks([MocapNormalizer(), MocapNormalizer(drop_constant=False)])
def test_sklearn_compatible(estimator, check):
    check(estimator)
