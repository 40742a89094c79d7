"""The Gaussian output: loss="gaussian", predict(return_std=True), score_samples, sampling."""

import pickle
import warnings

import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, TanhSequenceRegressor, load, save

LOW, HIGH = 0.25, 0.6  # the noise's standard deviation where x < 0 and where x > 0


def _heteroscedastic(n_sequences, random_state):
    """Per-step targets whose noise is known: mean 0.8 x_t, std LOW or HIGH by sign of x_t."""
    rng = np.random.RandomState(random_state)
    X = rng.normal(size=(n_sequences, 20, 1))
    std = np.where(X > 0, HIGH, LOW)
    return X, 0.8 * X + std * rng.normal(size=X.shape), std


def _quiet_fit(model, X, y=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(X, y)


@pytest.fixture(scope="module")
def heteroscedastic_model():
    X, y, _ = _heteroscedastic(300, random_state=0)
    # 360 updates: a moving average of the weights would lag behind them.
    model = GRUSequenceRegressor(
        hidden_size=8,
        loss="gaussian",
        batch_size=30,
        max_iter=40,
        learning_rate_init=0.01,
        random_state=0,
        ema_momentum=0.0,
    )
    return _quiet_fit(model, X, y)


@pytest.fixture
def walks():
    return np.cumsum(np.random.RandomState(1).normal(size=(6, 30, 3)), axis=1) * 0.3


@pytest.mark.slow
def test_the_learned_std_recovers_the_true_one(heteroscedastic_model):
    X, _, true_std = _heteroscedastic(200, random_state=1)
    _, std = heteroscedastic_model.predict(X, return_std=True)
    # Away from x = 0, where the true std jumps, each level within 15%.
    for level, where in ((HIGH, X > 0.3), (LOW, X < -0.3)):
        learned = float(np.median(std[where]))
        assert abs(learned - level) <= 0.15 * level, (level, learned)


@pytest.mark.slow
def test_the_95_percent_intervals_cover_95_percent_of_held_out_steps(heteroscedastic_model):
    X, y, _ = _heteroscedastic(200, random_state=2)
    mean, std = heteroscedastic_model.predict(X, return_std=True)
    coverage = float(np.mean(np.abs(y - mean) <= 1.959964 * std))
    assert 0.92 <= coverage <= 0.98, coverage


def _log_density(y, mean, std):
    return -0.5 * ((y - mean) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi)


@pytest.mark.parametrize("loss", ["gaussian", "squared_error"])
def test_score_samples_equals_the_log_density_by_hand_for_per_step_targets(loss):
    X, y, _ = _heteroscedastic(12, random_state=3)
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=4, loss=loss, max_iter=3, random_state=0), X, y
    )
    mean, std = model.predict(X, return_std=True)
    expected = _log_density(y, mean, std).sum(axis=(1, 2))
    np.testing.assert_allclose(model.score_samples(X, y), expected, rtol=1e-12)


@pytest.mark.parametrize("loss", ["gaussian", "squared_error"])
def test_score_samples_scores_the_next_steps_when_y_is_none(loss, walks):
    ragged = [walks[0], walks[1, :17], walks[2, :9]]
    model = _quiet_fit(
        TanhSequenceRegressor(hidden_size=4, loss=loss, max_iter=3, random_state=0), ragged
    )
    means, stds = model.predict(ragged, return_std=True)
    expected = [_log_density(s[1:], m[:-1], d[:-1]).sum() for s, m, d in zip(ragged, means, stds)]
    np.testing.assert_allclose(model.score_samples(ragged), expected, rtol=1e-12)


def test_squared_error_models_give_their_residual_std(walks):
    model = GRUSequenceRegressor(
        hidden_size=4, max_iter=3, error_model="independent", random_state=0
    )
    model = _quiet_fit(model, walks)
    mean, std = model.predict(walks, return_std=True)
    np.testing.assert_array_equal(mean, model.predict(walks))
    np.testing.assert_array_equal(std, np.broadcast_to(model.residual_std_, mean.shape))


def test_a_perfect_fit_has_no_log_likelihood_under_squared_error(walks):
    model = _quiet_fit(GRUSequenceRegressor(hidden_size=4, max_iter=2, random_state=0), walks)
    model.residual_std_ = np.zeros_like(model.residual_std_)
    with pytest.raises(ValueError, match="loss='gaussian'"):
        model.score_samples(walks)


def test_score_samples_is_for_models_of_sequences():
    X = np.random.RandomState(0).normal(size=(10, 5, 2))
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=3, loss="gaussian", max_iter=2, random_state=0),
        X,
        X[:, -1, 0],
    )
    assert not hasattr(model, "score_samples")
    with pytest.raises(AttributeError, match="score_samples") as error:
        model.score_samples(X)
    # The reason, with the way to the log-density, is the error's cause.
    assert "return_std=True" in str(error.value.__cause__ or error.value)
    # The log-density follows from the predicted mean and std as documented.
    mean, std = model.predict(X, return_std=True)
    assert mean.shape == std.shape == (10,) and (std > 0).all()


def test_sampling_from_the_gaussian_is_reproducible_and_zero_noise_is_the_mean(walks):
    model = _quiet_fit(
        GRUSequenceRegressor(
            hidden_size=5, loss="gaussian", max_iter=5, residual=True, random_state=0
        ),
        walks,
    )
    seeds = walks[:, :20]
    first = model.sample(seeds, 15, noise_scale=1.0, random_state=7)
    np.testing.assert_array_equal(first, model.sample(seeds, 15, noise_scale=1.0, random_state=7))
    assert not np.allclose(first, model.sample(seeds, 15, noise_scale=1.0, random_state=8))
    # noise_scale=0: the deterministic rollout of the means, step by step.
    mean_rollout = model.sample(seeds, 15)
    np.testing.assert_array_equal(
        mean_rollout, model.sample(seeds, 15, noise_scale=0.0, random_state=7)
    )
    frames, x = [], seeds
    for _ in range(15):
        nxt = model.predict(x)[:, -1:]
        frames.append(nxt)
        x = np.concatenate([x, nxt], axis=1)
    np.testing.assert_allclose(mean_rollout, np.concatenate(frames, axis=1), atol=1e-10)


def test_sampled_frames_spread_as_the_predicted_std(walks):
    """One step drawn many times: its spread is the predicted std times noise_scale."""
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=5, loss="gaussian", max_iter=5, random_state=0), walks
    )
    seed = np.repeat(walks[:1, :20], 4000, axis=0)
    draws = model.sample(seed, 1, noise_scale=0.5, random_state=0)[:, 0]
    mean, std = model.predict(walks[:1, :20], return_std=True)
    np.testing.assert_allclose(draws.mean(axis=0), mean[0, -1], atol=0.05 * std[0, -1].max())
    np.testing.assert_allclose(draws.std(axis=0), 0.5 * std[0, -1], rtol=0.05)


@pytest.mark.parametrize(
    "params",
    [
        dict(reset_after=False),
        dict(residual=True, rollout_steps=4, input_noise=0.05, window_length=10),
        dict(window_length=8, window_stride=4, dtype="float64"),
        dict(num_layers=2, early_stopping=True, validation_fraction=0.3),
    ],
)
def test_every_training_option_trains_a_gaussian_next_step_model(params, walks):
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=4, loss="gaussian", max_iter=3, random_state=0, **params),
        walks,
    )
    mean, std = model.predict(walks, return_std=True)
    assert np.isfinite(mean).all() and (std > 0).all() and np.isfinite(std).all()
    assert np.isfinite(model.score_samples(walks)).all()
    assert np.isfinite(model.sample(walks, 5, noise_scale=1.0, random_state=0)).all()


@pytest.mark.parametrize("target", ["last_1d", "last_2d", "per_step"])
def test_every_target_type_trains_with_the_gaussian_loss(target, walks):
    y = {"last_1d": walks[:, -1, 0], "last_2d": walks[:, -1, :2], "per_step": walks[..., :1] * 2}[
        target
    ]
    model = _quiet_fit(
        TanhSequenceRegressor(hidden_size=4, loss="gaussian", max_iter=3, random_state=0), walks, y
    )
    mean, std = model.predict(walks, return_std=True)
    assert mean.shape == std.shape == np.shape(y)
    assert (std > 0).all()


def test_the_std_stays_above_its_floor_for_noiseless_targets(walks):
    # A target the network can fit exactly: the std shrinks, but not to zero.
    X = walks
    model = _quiet_fit(
        GRUSequenceRegressor(
            hidden_size=6, loss="gaussian", max_iter=60, learning_rate_init=0.03, random_state=0
        ),
        X,
        np.zeros(X.shape[:2] + (1,)) + 0.5,
    )
    _, std = model.predict(X, return_std=True)
    assert (std > 0).all() and np.isfinite(model.loss_curve_).all()


def test_a_non_finite_std_is_a_clear_error(walks):
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=4, loss="gaussian", max_iter=2, random_state=0), walks
    )
    with torch.no_grad():
        model.module_.readout.bias[3:] = float("inf")
    with pytest.raises(ValueError, match="standard deviations are not finite"):
        model.predict(walks, return_std=True)


def test_warm_start_continues_a_gaussian_fit_and_refuses_a_change_of_loss(walks):
    model = GRUSequenceRegressor(
        hidden_size=4, loss="gaussian", max_iter=2, warm_start=True, random_state=0
    )
    _quiet_fit(model, walks)
    _quiet_fit(model, walks)
    assert model.n_iter_ == 4 and model.module_.gaussian
    with pytest.raises(ValueError, match="loss='squared_error' cannot change"):
        model.set_params(loss="squared_error").fit(walks)
    assert model.module_.gaussian and model.n_iter_ == 4


def test_gaussian_models_pickle_and_save_with_identical_outputs(walks, tmp_path):
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=4, loss="gaussian", max_iter=3, random_state=0), walks
    )
    expected = model.predict(walks, return_std=True)
    for copy in (
        pickle.loads(pickle.dumps(model)),
        load(save(model, tmp_path / "m.skgru")),
        clone(model).set_params(**model.get_params()),
    ):
        if not hasattr(copy, "module_"):
            assert copy.loss == "gaussian"
            continue
        for a, b in zip(copy.predict(walks, return_std=True), expected):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(copy.score_samples(walks), model.score_samples(walks))
        np.testing.assert_array_equal(
            copy.sample(walks, 4, noise_scale=1.0, random_state=0),
            model.sample(walks, 4, noise_scale=1.0, random_state=0),
        )


def test_the_loss_is_validated():
    with pytest.raises(ValueError, match="loss"):
        GRUSequenceRegressor(loss="laplace").fit(np.zeros((2, 4, 1)))


@pytest.mark.parametrize("fmt", ["safe", "pickle"])
def test_a_gaussian_model_saved_for_cuda_loads_on_the_cpu(walks, fmt, tmp_path, monkeypatch):
    model = _quiet_fit(
        GRUSequenceRegressor(hidden_size=4, loss="gaussian", max_iter=3, random_state=0), walks
    )
    expected = model.predict(walks, return_std=True)
    model.set_params(device="cuda")
    path = save(model, tmp_path / "cuda.skgru", format=fmt)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    loaded = load(path, allow_pickle=fmt == "pickle")
    assert next(loaded.module_.parameters()).device.type == "cpu"
    for a, b in zip(loaded.predict(walks, return_std=True), expected):
        np.testing.assert_array_equal(a, b)
