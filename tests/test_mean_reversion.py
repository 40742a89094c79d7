"""mean_reversion: a residual network's frames drawn back toward the training mean."""

import warnings

import numpy as np
import pytest
import torch
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, TanhSequenceRegressor, load, save
from skgru._nn.network import SequenceNetwork


def _walks(n=6, length=60, d=2, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(length)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, size=(n, 1, d))
    return np.sin(0.3 * t + phase) + 0.05 * rng.normal(size=(n, length, d))


def _fit(X, **params):
    params = {"hidden_size": 4, "max_iter": 2, "random_state": 0, **params}
    model = GRUSequenceRegressor(**params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(X)


def test_a_reverting_network_adds_its_change_to_the_input_drawn_toward_the_mean():
    net = SequenceNetwork("gru", 2, 3, 2, residual=True, mean_reversion=0.25).double()
    with torch.no_grad():
        net.readout.weight.zero_()
        net.readout.bias.copy_(torch.tensor([0.5, -1.0]))
        net.output_offset.copy_(torch.tensor([0.1, 0.2], dtype=torch.float64))
        net.output_scale.copy_(torch.tensor([2.0, 3.0]))
        net.input_offset.copy_(torch.tensor([1.0, 1.0]))
        out, _ = net(torch.tensor([[[2.0, -1.0]]], dtype=torch.float64))
    # x - 0.25 (x - mean) = (1.75, -0.5); plus offset + scale * bias = (1.1, -2.8).
    np.testing.assert_allclose(out[0, 0].numpy(), [2.85, -3.3], rtol=1e-12)
    assert net.config["mean_reversion"] == 0.25
    assert "input_offset" in net.state_dict()
    # Without it the network has no such buffer: older files keep their weights' names.
    assert "input_offset" not in SequenceNetwork("gru", 2, 3, 2, residual=True).state_dict()


@pytest.mark.parametrize("value", [-0.1, 1.0])
def test_a_network_refuses_a_reversion_outside_zero_to_one(value):
    with pytest.raises(ValueError, match="mean_reversion must be in \\[0, 1\\)"):
        SequenceNetwork("gru", 2, 3, 2, residual=True, mean_reversion=value)
    with pytest.raises(ValueError, match="mean_reversion needs residual=True"):
        SequenceNetwork("gru", 2, 3, 2, mean_reversion=0.1)


@pytest.mark.parametrize(
    "params, expected",
    [
        ({"loss": "gaussian"}, 0.05),
        ({"loss": "gaussian_mixture", "n_components": 2}, 0.05),
        ({}, 0.0),
        ({"loss": "squared_error"}, 0.0),
        ({"loss": "gaussian", "residual": False}, 0.0),
        ({"loss": "huber", "mean_reversion": 0.2}, 0.2),
    ],
)
def test_auto_reverts_the_networks_that_define_a_distribution_to_sample(params, expected):
    X = _walks()
    model = _fit(X, early_stopping=False, window_length=None, **params)
    assert model.mean_reversion_ == expected
    assert model.module_.mean_reversion == expected
    if expected:
        # The mean of every training input (whole sequences, all of them trained on).
        np.testing.assert_allclose(
            model.module_.input_offset.numpy(), X[:, :-1].reshape(-1, 2).mean(axis=0), rtol=1e-5
        )


def test_fits_with_targets_do_not_revert():
    X = _walks()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = GRUSequenceRegressor(hidden_size=4, max_iter=2, loss="gaussian", random_state=0)
        model.fit(X, X[..., ::-1])
    assert model.residual_ is False and model.mean_reversion_ == 0.0


@pytest.mark.parametrize("Estimator", [GRUSequenceRegressor, TanhSequenceRegressor])
def test_a_reversion_for_a_network_that_is_not_residual_is_refused(Estimator):
    X = _walks()
    model = Estimator(hidden_size=4, max_iter=2, residual=False, mean_reversion=0.1)
    with pytest.raises(ValueError, match="mean_reversion=0.1 .* this network is not residual"):
        model.fit(X)


def test_the_start_of_a_reverting_fit_is_the_input_drawn_toward_the_mean():
    # The readout of the change starts at zero; one step of a tiny learning
    # rate leaves it there to within the tolerance.
    X = _walks()
    model = _fit(
        X,
        loss="gaussian",
        mean_reversion=0.5,
        learning_rate_init=1e-12,
        max_iter=1,
        early_stopping=False,
        window_length=None,
        ema_momentum=0.0,
    )
    inputs = X[:, :-1]
    mean = inputs.reshape(-1, 2).mean(axis=0)
    base = inputs - 0.5 * (inputs - mean)
    change = (X[:, 1:] - base).reshape(-1, 2).mean(axis=0)
    np.testing.assert_allclose(model.predict(X)[:, :-1], base + change, atol=1e-5)


def test_reverting_samples_stay_nearer_the_data_than_accumulated_changes():
    # A network fitted for a few epochs, then sampled at its own spread for
    # 600 steps: without reversion the drawn changes add up and the frames
    # wander off; drawn back by a fifth each step, they stay near the data.
    X = _walks(n=8, length=80)
    largest = {}
    for reversion in (0.0, 0.2):
        model = _fit(X, loss="gaussian", mean_reversion=reversion, max_iter=20, hidden_size=8)
        frames = model.sample(X[:4, :40], 600, noise_scale=1.0, random_state=0)
        largest[reversion] = np.abs(frames[:, 100:]).max()
    assert largest[0.2] < 3.0 < largest[0.0]


def test_warm_start_refuses_another_reversion():
    X = _walks()
    model = _fit(X, loss="gaussian", warm_start=True)
    with pytest.raises(ValueError, match="mean_reversion=0.2 \\(fitted: 0.05\\)"):
        model.set_params(mean_reversion=0.2).fit(X)


def test_safe_files_keep_the_reversion(tmp_path):
    X = _walks()
    model = _fit(X, loss="gaussian")
    loaded = load(save(model, tmp_path / "m.skgru"))
    assert loaded.mean_reversion_ == 0.05
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    np.testing.assert_array_equal(
        loaded.sample(X[:2, :30], 20, noise_scale=1.0, random_state=0),
        model.sample(X[:2, :30], 20, noise_scale=1.0, random_state=0),
    )


def _generated_step_by_step(model, seed, n_steps):
    """Each next frame predicted from the whole sequence so far: the plain loop."""
    frames = seed
    for _ in range(n_steps):
        frames = np.concatenate([frames, model.predict(frames)[:, -1:]], axis=1)
    return frames[:, seed.shape[1] :]


@pytest.mark.parametrize(
    "params",
    [
        {"loss": "gaussian"},
        {"loss": "huber", "mean_reversion": 0.3, "num_layers": 2},
        {"loss": "gaussian", "mean_reversion": 0.3, "input_differences": "only"},
        {"loss": "gaussian_mixture", "n_components": 2, "mean_reversion": 0.3},
    ],
    ids=["gaussian", "two-layers", "changes-only", "mixture"],
)
def test_a_reverting_model_generates_as_the_plain_loop(params):
    # The fast loops (the stepper, the mixture's) against predict on the
    # growing sequence; float64 so that they agree to rounding.
    X = _walks()
    model = _fit(X, dtype="float64", max_iter=3, **params)
    assert model.mean_reversion_ > 0
    seed = X[:3, :30]
    np.testing.assert_allclose(
        model.sample(seed, 12), _generated_step_by_step(model, seed, 12), rtol=1e-9, atol=1e-12
    )
    drawn = model.sample(seed, 12, noise_scale=1.0, random_state=0)
    assert drawn.shape == (3, 12, 2) and np.isfinite(drawn).all()


def test_an_ensemble_of_reverting_networks_generates_as_the_plain_loop():
    from skgru import SeedEnsembleRegressor

    X = _walks()
    member = GRUSequenceRegressor(hidden_size=4, max_iter=2, loss="gaussian", dtype="float64")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ensemble = SeedEnsembleRegressor(member, n_estimators=2, random_state=0).fit(X)
    assert all(m.mean_reversion_ == 0.05 for m in ensemble.estimators_)
    seed = X[:2, :30]
    np.testing.assert_allclose(
        ensemble.sample(seed, 8), _generated_step_by_step(ensemble, seed, 8), rtol=1e-9
    )


def test_the_validation_score_is_of_the_change_from_the_input_itself():
    # The pull is part of what the network predicts, not of what it is scored
    # against: the same predictions score the same whatever the reversion.
    from skgru._nn import training

    rng = np.random.default_rng(0)
    inputs, targets = rng.normal(size=(3, 5, 2)), rng.normal(size=(3, 5, 2))
    net = SequenceNetwork("gru", 2, 3, 2, residual=True, mean_reversion=0.5).double()
    net.input_offset.copy_(torch.tensor([4.0, -4.0], dtype=torch.float64))
    steps = training.RealSteps(net, inputs, targets, np.ones((3, 5)))
    predictions, truth = steps.predict(np.arange(3), 3)
    change, true_change = steps.predict_change(np.arange(3), 3)
    flat = inputs.reshape(-1, 2)
    np.testing.assert_allclose(change, predictions - flat)
    np.testing.assert_allclose(true_change, truth - flat)


def test_pickles_keep_the_reversion_and_a_file_must_agree_with_its_network():
    import pickle

    X = _walks()
    model = _fit(X, loss="gaussian")
    loaded = pickle.loads(pickle.dumps(model))
    assert loaded.module_.mean_reversion == 0.05
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    loaded.mean_reversion_ = 0.7
    with pytest.raises(ValueError, match="mean_reversion_=0.7 for a network of 0.05"):
        loaded._check_fitted_state()
