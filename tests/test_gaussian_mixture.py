"""loss="gaussian_mixture": a mixture of diagonal Gaussians at every step (a density network)."""

import math
import pickle
import warnings

import numpy as np
import pytest
import torch
from scipy.special import logsumexp
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, SeedEnsembleRegressor, TanhSequenceRegressor, load, save
from skgru._nn import devices, inference
from skgru._nn.network import MIN_STD, SequenceNetwork, build_network
from skgru._nn.training import _gaussian_nll
from skgru._sequences import check_sequences


def _quiet_fit(model, X, y=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(X) if y is None else model.fit(X, y)


def _signs(n_sequences, length, n_features, random_state, noise=0.05):
    """Next frames of +-1 with a fair sign shared by every feature, plus a little noise.

    Given the past, a frame is one of two points: a Gaussian can only put its
    mean between them, a mixture of two Gaussians on each.
    """
    rng = np.random.RandomState(random_state)
    signs = rng.choice([-1.0, 1.0], size=(n_sequences, length, 1))
    return signs + noise * rng.normal(size=(n_sequences, length, n_features))


@pytest.fixture(scope="module")
def signs():
    return _signs(16, 40, 2, random_state=0)


def _model(loss, **params):
    params = {
        "hidden_size": 8,
        "max_iter": 60,
        "window_length": None,
        "early_stopping": False,
        "random_state": 0,
        "learning_rate_init": 0.01,
        **params,
    }
    return GRUSequenceRegressor(loss=loss, **params)


# Not residual: the two next frames are then the same whatever the input, and
# the components need not learn to move with it.
@pytest.fixture(scope="module")
def mixture_model(signs):
    return _quiet_fit(_model("gaussian_mixture", n_components=2, residual=False), signs)


@pytest.fixture(scope="module")
def gaussian_model(signs):
    return _quiet_fit(_model("gaussian", residual=False), signs)


# ------------------------------------------------------------- the network


def _hand_mixture(raw, k, d):
    """Weights, means and stds of one step's readout ``raw`` (numpy), as the layout documents."""
    means = raw[: k * d].reshape(k, d)
    stds = np.log1p(np.exp(raw[k * d : 2 * k * d])).reshape(k, d) + MIN_STD
    logits = raw[2 * k * d :]
    weights = np.exp(logits - logits.max())
    return weights / weights.sum(), means, stds


def test_a_mixture_readout_holds_each_components_means_deviations_and_weight():
    network = SequenceNetwork("gru", 3, 5, 2, gaussian=True, n_components=4)
    assert network.readout.out_features == 4 * (2 * 2 + 1)
    assert network.config["n_components"] == 4
    copy = SequenceNetwork(**network.config)
    assert copy.readout.out_features == network.readout.out_features
    # A single Gaussian keeps its layout: the means, then the deviations.
    assert SequenceNetwork("gru", 3, 5, 2, gaussian=True).readout.out_features == 4


def test_a_mixture_needs_a_gaussian_output():
    with pytest.raises(ValueError, match="n_components above 1 needs gaussian"):
        SequenceNetwork("gru", 3, 5, 2, n_components=2)


def test_the_mixtures_mean_std_and_loss_equal_the_hand_worked_values():
    k, d = 2, 2
    network = SequenceNetwork("gru", d, 3, d, gaussian=True, n_components=k).double()
    raw = np.array([0.5, -1.0, 2.0, 0.0, 0.3, -0.2, 1.1, 0.0, 0.4, -0.6])
    target = np.array([1.5, -0.5])
    weights, means, stds = _hand_mixture(raw, k, d)
    # By hand: weights softmax(0.4, -0.6); stds softplus + floor.
    np.testing.assert_allclose(weights, [1 / (1 + math.exp(-1.0)), 1 / (1 + math.exp(1.0))])
    mean = weights @ means
    second = weights @ (stds**2 + means**2)
    # The mixture's own deviation; its components are floored already.
    std = np.sqrt(np.maximum(second - mean**2, MIN_STD**2))
    log_density = logsumexp(
        [
            np.log(w)
            + sum(
                -0.5 * ((t - m) / s) ** 2 - math.log(s) - 0.5 * math.log(2 * math.pi)
                for t, m, s in zip(target, mu, sd)
            )
            for w, mu, sd in zip(weights, means, stds)
        ]
    )
    out = torch.tensor(raw).reshape(1, 1, -1)
    np.testing.assert_allclose(network.from_standardised(out, None).numpy().ravel(), mean)
    np.testing.assert_allclose(network.standardised_std(out).numpy().ravel(), std)
    nll = _gaussian_nll(network, out, torch.tensor(target).reshape(1, 1, d)).numpy().ravel()
    # The step's negative log-density, shared equally by its d values.
    np.testing.assert_allclose(nll, [-log_density / d] * d, rtol=1e-12)


def test_a_single_gaussian_is_a_mixture_of_one_component():
    network = SequenceNetwork("gru", 2, 3, 2, gaussian=True).double()
    out = torch.tensor([[[0.5, -1.0, 0.3, -0.2]]])
    log_weights, means, stds = network.mixture(out)
    assert log_weights.shape == (1, 1, 1) and float(log_weights) == 0.0
    np.testing.assert_array_equal(means.numpy().ravel(), [0.5, -1.0])
    np.testing.assert_array_equal(
        stds.numpy().ravel(), network.standardised_std(out).numpy().ravel()
    )


def test_a_residual_mixtures_components_start_near_no_change_and_apart():
    network = build_network(
        devices.make_generator(0), "gru", 3, 16, 3, residual=True, gaussian=True, n_components=3
    )
    x = torch.zeros(1, 1, 3)
    means = network.mixture(network.standardised(x)[0])[1][0, 0]
    assert float(means.abs().max()) < 0.2
    assert not torch.allclose(means[0], means[1])


# --------------------------------------------------------- the estimator


def test_the_mixture_learns_two_modes_that_one_gaussian_cannot(mixture_model, gaussian_model):
    held_out = _signs(8, 40, 2, random_state=1)
    per_frame = {
        name: model.score_samples(held_out).sum() / (8 * 39)
        for name, model in (("mixture", mixture_model), ("gaussian", gaussian_model))
    }
    # Two points 2 apart: a Gaussian's best is a deviation of 1 around 0, about
    # -2.84 nats per frame of 2 values; a mixture's best, two Gaussians of
    # deviation 0.05 on the points, is about +3.5.
    assert per_frame["gaussian"] < -2.5
    assert per_frame["mixture"] > -1.0


def test_predict_gives_the_mixtures_mean_and_std(mixture_model, signs):
    X = signs[:3]
    mean, std = mixture_model.predict(X, return_std=True)
    seqs = check_sequences(mixture_model, X, reset=False)
    log_w, means, stds = inference.forward_mixture(
        devices.as_float64(mixture_model.module_), seqs.padded, batch_size=8, chunk_length=100
    )
    w = np.exp(log_w)[..., None]
    means = means.reshape(*means.shape[:2], 2, 2)
    stds = stds.reshape(*stds.shape[:2], 2, 2)
    by_hand = (w * means).sum(axis=2)
    np.testing.assert_allclose(mean, by_hand, rtol=1e-10, atol=1e-12)
    second = (w * (stds**2 + means**2)).sum(axis=2)
    scale = mixture_model.module_.output_scale.double().numpy()
    np.testing.assert_allclose(
        std, np.sqrt(np.maximum(second - by_hand**2, (MIN_STD * scale) ** 2)), rtol=1e-6, atol=1e-9
    )
    assert np.allclose(w.sum(axis=2), 1.0)


def _rows_log_density_by_hand(true, log_w, means, stds):
    """Each row's mixture log-density, a loop over rows and components."""
    density = np.zeros(len(true))
    for row in range(len(true)):
        density[row] = logsumexp(
            [
                log_w[row, c]
                + np.sum(
                    -0.5 * ((true[row] - means[row, c]) / stds[row, c]) ** 2
                    - np.log(stds[row, c])
                    - 0.5 * np.log(2 * np.pi)
                )
                for c in range(log_w.shape[1])
            ]
        )
    return density


def test_score_samples_is_the_mixture_density_of_each_steps_targets(mixture_model, signs):
    X = signs[:3]
    seqs = check_sequences(mixture_model, X, reset=False)
    true, log_w, means, stds, owner = mixture_model._scored_mixture(seqs, None, "score_samples")
    assert true.shape == (3 * 39, 2) and log_w.shape == (3 * 39, 2)
    by_hand = np.bincount(
        owner, weights=_rows_log_density_by_hand(true, log_w, means, stds), minlength=3
    )
    np.testing.assert_allclose(mixture_model.score_samples(X), by_hand, rtol=1e-10)
    # The targets are the next frames.
    np.testing.assert_array_equal(true[:39], X[0, 1:])


def test_sampling_draws_one_component_for_a_whole_frame(mixture_model, gaussian_model, signs):
    seeds = np.repeat(signs[:1, :20], 400, axis=0)
    for model, near_a_mode, same_sign in ((mixture_model, 0.6, 0.95), (gaussian_model, 0.4, 0.6)):
        frames = model.sample(seeds, n_steps=1, noise_scale=1.0, random_state=0)[:, 0]
        share_near = np.mean(np.abs(np.abs(frames) - 1.0) < 0.3)
        share_same = np.mean(np.sign(frames[:, 0]) == np.sign(frames[:, 1]))
        if model is mixture_model:
            assert share_near > near_a_mode and share_same > same_sign
            # Both modes are drawn, about half each.
            assert 0.35 < np.mean(frames[:, 0] > 0) < 0.65
        else:
            assert share_near < near_a_mode and share_same < same_sign


def test_mixture_sampling_is_reproducible_and_zero_noise_is_the_mean_rollout(mixture_model, signs):
    seeds = signs[:4, :20]
    a = mixture_model.sample(seeds, n_steps=6, noise_scale=1.0, random_state=3)
    b = mixture_model.sample(seeds, n_steps=6, noise_scale=1.0, random_state=3)
    c = mixture_model.sample(seeds, n_steps=6, noise_scale=1.0, random_state=4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    state = np.random.get_state()[1].copy(), torch.random.get_rng_state().clone()
    mixture_model.sample(seeds, n_steps=3, noise_scale=1.0, random_state=0)
    assert (np.random.get_state()[1] == state[0]).all()
    assert torch.equal(torch.random.get_rng_state(), state[1])
    # noise_scale=0: each frame is the mixture's mean, fed back.
    rollout = mixture_model.sample(seeds, n_steps=3)
    context = seeds
    for step in range(3):
        frame = mixture_model.predict(context)[:, -1]
        np.testing.assert_allclose(rollout[:, step], frame, rtol=1e-10, atol=1e-12)
        context = np.concatenate([context, frame[:, None]], axis=1)


def test_half_the_noise_scale_halves_each_draws_distance_from_the_mean(mixture_model, signs):
    seeds = signs[:3, :20]
    full = mixture_model.sample(seeds, n_steps=1, noise_scale=1.0, random_state=5)[:, 0]
    half = mixture_model.sample(seeds, n_steps=1, noise_scale=0.5, random_state=5)[:, 0]
    mean = mixture_model.predict(seeds)[:, -1]
    np.testing.assert_allclose(half - mean, 0.5 * (full - mean), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    "params",
    [
        {"residual": True, "input_differences": True, "rollout_steps": 4, "input_noise": 0.05},
        {"residual": False, "input_differences": False, "rollout_steps": 0},
    ],
    ids=["residual-differences-rollouts", "plain"],
)
def test_every_training_option_trains_a_mixture(params, signs):
    model = _quiet_fit(_model("gaussian_mixture", n_components=3, max_iter=3, **params), signs)
    assert np.isfinite(model.loss_curve_).all()
    assert np.isfinite(model.score_samples(signs[:2])).all()
    assert np.isfinite(
        model.sample(signs[:2, :10], n_steps=4, noise_scale=1.0, random_state=0)
    ).all()


def test_a_mixture_trains_for_per_step_targets_and_the_tanh_cell(signs):
    X, y = signs[:, :-1], signs[:, 1:, :1]
    model = _quiet_fit(_model("gaussian_mixture", n_components=2, max_iter=3), X, y)
    assert model.predict(X).shape == y.shape
    assert model.score_samples(X, y).shape == (len(X),)
    tanh = TanhSequenceRegressor(
        hidden_size=4, max_iter=2, loss="gaussian_mixture", n_components=2, random_state=0
    )
    assert _quiet_fit(tanh, signs).module_.n_components == 2


def test_warm_start_refuses_another_number_of_components(signs):
    model = _quiet_fit(
        _model("gaussian_mixture", n_components=2, max_iter=2, warm_start=True), signs
    )
    _quiet_fit(model, signs)
    assert model.n_iter_ == 4
    model.set_params(n_components=3)
    with pytest.raises(ValueError, match="n_components=3 cannot change the network's output"):
        model.fit(signs)
    model.set_params(n_components=2, loss="gaussian")
    with pytest.raises(ValueError, match="fitted with loss='gaussian_mixture' with n_components=2"):
        model.fit(signs)


@pytest.mark.parametrize("n_components", [0, 1.5, "3"])
def test_n_components_is_validated(n_components, signs):
    with pytest.raises(ValueError, match="n_components"):
        GRUSequenceRegressor(loss="gaussian_mixture", n_components=n_components).fit(signs)


def test_n_components_is_unused_by_the_other_losses(signs):
    a = _quiet_fit(_model("gaussian", max_iter=2, n_components=2), signs)
    b = _quiet_fit(_model("gaussian", max_iter=2, n_components=7), signs)
    np.testing.assert_array_equal(a.predict(signs[:2]), b.predict(signs[:2]))
    assert a.module_.n_components == 1


@pytest.mark.parametrize("fmt", ["safe", "pickle"])
def test_a_mixture_model_saves_and_loads_with_identical_outputs(
    mixture_model, signs, fmt, tmp_path
):
    if fmt == "safe":
        path = tmp_path / "mixture.skgru"
        save(mixture_model, path)
        loaded = load(path)
    else:
        loaded = pickle.loads(pickle.dumps(mixture_model))
    X = signs[:2]
    np.testing.assert_array_equal(loaded.predict(X), mixture_model.predict(X))
    np.testing.assert_array_equal(loaded.score_samples(X), mixture_model.score_samples(X))
    np.testing.assert_array_equal(
        loaded.sample(X[:, :10], 5, noise_scale=1.0, random_state=0),
        mixture_model.sample(X[:, :10], 5, noise_scale=1.0, random_state=0),
    )
    assert loaded.module_.n_components == 2


def test_an_ensemble_of_mixtures_scores_the_equal_mixture_of_their_mixtures(signs):
    ensemble = SeedEnsembleRegressor(
        _model("gaussian_mixture", n_components=2, max_iter=3), n_estimators=2, random_state=0
    )
    _quiet_fit(ensemble, signs)
    X = signs[:3]
    seqs = check_sequences(ensemble.estimators_[0], X, reset=False)
    per_member = []
    for member in ensemble.estimators_:
        true, log_w, means, stds, owner = member._scored_mixture(seqs, None, "score_samples")
        per_member.append(_rows_log_density_by_hand(true, log_w, means, stds))
    per_row = logsumexp(per_member, axis=0) - np.log(2)
    by_hand = np.bincount(owner, weights=per_row, minlength=3)
    np.testing.assert_allclose(ensemble.score_samples(X), by_hand, rtol=1e-10)
    frames = ensemble.sample(X[:, :10], n_steps=3, noise_scale=1.0, random_state=0)
    assert frames.shape == (3, 3, 2) and np.isfinite(frames).all()
