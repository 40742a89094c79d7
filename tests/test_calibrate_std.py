"""calibrate_std: a Gaussian network's deviations scaled to its held-out errors."""

import copy
import pickle
import warnings

import numpy as np
import pytest
import torch
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, SeedEnsembleRegressor, load, save
from skgru._nn.network import SequenceNetwork


def _walks(n=6, length=80, d=2, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(length)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, size=(n, 1, d))
    # The second output noisier: its deviations need another scale.
    noise = np.array([0.05, 0.2]) * rng.normal(size=(n, length, d))
    return np.sin(0.3 * t + phase) + noise


def _fit(X, **params):
    params = {
        "hidden_size": 6,
        "max_iter": 8,
        "random_state": 0,
        "loss": "gaussian",
        "calibrate_std": True,
        **params,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return GRUSequenceRegressor(**params).fit(X)


def _held_out_errors(model, X):
    """Next-step errors on the held-out tails (the last tenth of each sequence's
    targets), in units of the fitted model's deviations: worked out apart from the fit."""
    mean, std = model.predict(X, return_std=True)
    n_targets = X.shape[1] - 1
    n_held = int(np.clip(np.round(model.validation_fraction * n_targets), 1, n_targets - 1))
    steps = slice(n_targets - n_held, n_targets)
    return ((X[:, 1:] - mean[:, :-1]) / std[:, :-1])[:, steps]


def test_the_network_multiplies_its_deviations_by_its_scale():
    torch.manual_seed(0)
    plain = SequenceNetwork("gru", 2, 3, 2, residual=True, gaussian=True).double()
    calibrated = SequenceNetwork("gru", 2, 3, 2, residual=True, gaussian=True, calibrated_std=True)
    calibrated = calibrated.double()
    calibrated.load_state_dict({**plain.state_dict(), "std_scale": calibrated.std_scale})
    np.testing.assert_array_equal(calibrated.std_scale.numpy(), [1.0, 1.0])
    calibrated.std_scale.copy_(torch.tensor([2.0, 0.5], dtype=torch.float64))
    x = torch.randn(2, 5, 2, dtype=torch.float64)
    mean, std, _ = plain.forward_distribution(x)
    mean_c, std_c, _ = calibrated.forward_distribution(x)
    torch.testing.assert_close(mean_c, mean)
    torch.testing.assert_close(std_c, std * torch.tensor([2.0, 0.5], dtype=torch.float64))
    # The components' view of the one Gaussian agrees.
    stds = calibrated.mixture(calibrated.standardised(x)[0])[2][..., 0, :]
    torch.testing.assert_close(stds * calibrated.output_scale, std_c)
    assert calibrated.config["calibrated_std"] is True
    assert (
        SequenceNetwork(**calibrated.config).state_dict().keys() == calibrated.state_dict().keys()
    )
    # Networks without it keep the names of their weights.
    assert "std_scale" not in plain.state_dict()


@pytest.mark.parametrize("kind", [{}, {"n_components": 2}])
def test_the_network_refuses_a_scale_for_anything_but_one_gaussian(kind):
    with pytest.raises(ValueError, match="calibrated_std needs a single Gaussian output"):
        SequenceNetwork("gru", 2, 3, 2, gaussian=bool(kind), calibrated_std=True, **kind)


def test_a_fit_scales_the_deviations_to_the_held_out_errors():
    X = _walks()
    model = _fit(X)
    assert model.std_scale_.shape == (2,) and np.all(model.std_scale_ > 0)
    # Measured apart, the held-out errors in units of the calibrated
    # deviations have a root mean square of 1 for each output.
    errors = _held_out_errors(model, X)
    np.testing.assert_allclose(np.sqrt(np.mean(errors**2, axis=(0, 1))), 1.0, rtol=1e-4)
    # Without the calibration the same training gives the same means and
    # deviations narrower or wider by the scale.
    plain = _fit(X, calibrate_std=False)
    assert plain.std_scale_ is None and not plain.module_.calibrated_std
    mean, std = model.predict(X, return_std=True)
    mean_p, std_p = plain.predict(X, return_std=True)
    np.testing.assert_array_equal(mean, mean_p)
    np.testing.assert_allclose(std / std_p, np.broadcast_to(model.std_scale_, std.shape), rtol=1e-5)
    # This network's deviations, learnt on the training steps, were off on
    # the held-out ones: the scale moved them.
    assert np.abs(np.log(model.std_scale_)).max() > 0.05


def test_the_scale_is_measured_as_predict_runs_the_held_out_steps():
    # Sequences longer than a training window: the held-out tails are
    # predicted in their whole sequences, not from windows' zero states.
    X = _walks(n=4, length=260)
    model = _fit(X, max_iter=4)
    assert model.window_length < X.shape[1]
    errors = _held_out_errors(model, X)
    np.testing.assert_allclose(np.sqrt(np.mean(errors**2, axis=(0, 1))), 1.0, rtol=1e-4)


def _without_scale(model):
    plain = copy.deepcopy(model)
    for member in getattr(plain, "estimators_", [plain]):
        member.module_.std_scale.fill_(1.0)
    return plain


def _first_draws(model, seed, **params):
    mean = model.sample(seed, 1, **params)
    return model.sample(seed, 1, noise_scale=1.0, random_state=0, **params) - mean


def test_an_ensemble_samples_from_its_calibrated_members():
    X = _walks()
    member = GRUSequenceRegressor(
        hidden_size=4, max_iter=3, loss="gaussian", calibrate_std=True, dtype="float64"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ensemble = SeedEnsembleRegressor(member, n_estimators=2, random_state=0).fit(X)
    plain = _without_scale(ensemble)
    seed = X[:3, :40]
    # Each frame is drawn around the mean with the mixture's deviation, the
    # one predict gives: the same draws, widened as that deviation is.
    std = ensemble.predict(seed, return_std=True)[1][:, -1:]
    std_plain = plain.predict(seed, return_std=True)[1][:, -1:]
    assert not np.allclose(std, std_plain)
    np.testing.assert_allclose(
        _first_draws(ensemble, seed) / _first_draws(plain, seed), std / std_plain, rtol=1e-6
    )


def test_the_ar1_error_model_keeps_its_means_and_scales_its_deviations():
    X = _walks()
    model = _fit(X, error_model="ar1", dtype="float64")
    plain = _without_scale(model)
    seed = X[:3, :40]
    # rho times the deviation times the last standardised error: the scale cancels.
    np.testing.assert_allclose(model.predict(seed), plain.predict(seed), rtol=1e-12)
    std, std_plain = (
        model.predict(seed, return_std=True)[1],
        plain.predict(seed, return_std=True)[1],
    )
    np.testing.assert_allclose(std / std_plain, np.broadcast_to(model.std_scale_, std.shape))
    np.testing.assert_allclose(
        _first_draws(model, seed) / _first_draws(plain, seed),
        np.broadcast_to(model.std_scale_, (3, 1, 2)),
        rtol=1e-6,
    )


def test_sampling_draws_from_the_calibrated_deviations():
    X = _walks()
    model = _fit(X)
    plain = copy.deepcopy(model)
    plain.module_.std_scale.fill_(1.0)
    seed = X[:3, :40]
    mean = model.sample(seed, 1)
    drawn = model.sample(seed, 1, noise_scale=1.0, random_state=0)
    drawn_plain = plain.sample(seed, 1, noise_scale=1.0, random_state=0)
    np.testing.assert_allclose(
        (drawn - mean) / (drawn_plain - mean),
        np.broadcast_to(model.std_scale_, mean.shape),
        rtol=1e-5,
    )


def test_score_samples_uses_the_calibrated_deviations():
    X = _walks()
    model, plain = _fit(X), _fit(X, calibrate_std=False)
    mean, std = model.predict(X, return_std=True)
    errors = (X[:, 1:] - mean[:, :-1]) / std[:, :-1]
    by_hand = -0.5 * errors**2 - np.log(std[:, :-1]) - 0.5 * np.log(2 * np.pi)
    scores = model.score_samples(X)
    assert not np.allclose(scores, plain.score_samples(X))
    np.testing.assert_allclose(scores, by_hand.sum(axis=(1, 2)), rtol=1e-5)


def test_deviations_are_the_networks_own_by_default():
    model = _fit(_walks(), max_iter=2, calibrate_std=GRUSequenceRegressor().calibrate_std)
    assert model.calibrate_std is False and model.std_scale_ is None
    assert not model.module_.calibrated_std
    assert "std_scale" not in model.module_.state_dict()


@pytest.mark.parametrize(
    "params, message",
    [
        ({"loss": "huber"}, "loss='huber' predicts no deviations"),
        ({"loss": "gaussian_mixture", "n_components": 2}, "outputs a mixture"),
        (
            {"loss": "gaussian", "early_stopping": False},
            "holds none out \\(early_stopping=False\\)",
        ),
    ],
)
def test_calibrate_std_true_says_what_it_needs(params, message):
    model = GRUSequenceRegressor(hidden_size=4, max_iter=2, calibrate_std=True, **params)
    with pytest.raises(ValueError, match=f"calibrate_std=True .*{message}"):
        model.fit(_walks())


def test_a_warm_start_goes_on_from_the_scale_and_refuses_to_drop_it():
    X = _walks()
    model = _fit(X, warm_start=True)
    first = model.std_scale_.copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.set_params(max_iter=3).fit(X)
    # Measured again on the weights trained on: still 1 on the held-out steps.
    errors = _held_out_errors(model, X)
    np.testing.assert_allclose(np.sqrt(np.mean(errors**2, axis=(0, 1))), 1.0, rtol=1e-4)
    assert not np.array_equal(model.std_scale_, first)
    with pytest.raises(ValueError, match="calibrate_std=False \\(fitted: True\\)"):
        model.set_params(calibrate_std=False).fit(X)


def test_an_ensemble_of_gaussian_members_is_calibrated_member_by_member():
    X = _walks()
    member = GRUSequenceRegressor(hidden_size=4, max_iter=3, loss="gaussian", calibrate_std=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ensemble = SeedEnsembleRegressor(member, n_estimators=2, random_state=0).fit(X)
    scales = [m.std_scale_ for m in ensemble.estimators_]
    assert all(s is not None for s in scales) and not np.array_equal(*scales)


def test_files_and_pickles_keep_the_scale_and_must_agree_with_the_network(tmp_path):
    X = _walks()
    model = _fit(X)
    for loaded in (load(save(model, tmp_path / "m.skgru")), pickle.loads(pickle.dumps(model))):
        np.testing.assert_array_equal(loaded.std_scale_, model.std_scale_)
        np.testing.assert_array_equal(
            loaded.predict(X, return_std=True)[1], model.predict(X, return_std=True)[1]
        )
    broken = pickle.loads(pickle.dumps(model))
    broken.std_scale_ = model.std_scale_ * 2
    with pytest.raises(ValueError, match="a std_scale_ that is not the network's std_scale"):
        broken._check_fitted_state()
    broken.std_scale_ = None
    with pytest.raises(ValueError, match="a std_scale_ that is not the network's std_scale"):
        broken._check_fitted_state()
    plain = _fit(X, calibrate_std=False)
    plain.std_scale_ = np.ones(2)
    with pytest.raises(ValueError, match="a std_scale_ for a network whose deviations are its own"):
        plain._check_fitted_state()
    broken = pickle.loads(pickle.dumps(model))
    broken.module_.std_scale.fill_(-1.0)
    broken.std_scale_ = broken.module_.std_scale.double().numpy().copy()
    with pytest.raises(ValueError, match="std_scale that is not positive and finite"):
        broken._check_fitted_state()
