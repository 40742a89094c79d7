"""``ema_momentum``: the fitted weights are a moving average of the trained ones."""

import copy
import warnings

import numpy as np
import pytest
import torch
from conftest import next_step_trainer, one_epoch_network
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, TanhSequenceRegressor
from skgru._nn import devices


def _walks(n=6, length=30, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(length)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, size=(n, 1, 2))
    return np.sin(0.3 * t + phase) + 0.05 * rng.standard_normal((n, length, 2))


def _fitted_module():
    return one_epoch_network(_walks())


def _trainer(module, ema_momentum):
    return next_step_trainer(
        module,
        _walks(),
        learning_rate=0.05,
        generator=devices.make_generator(0),
        input_noise=0.1,
        rollout_steps=3,
        ema_momentum=ema_momentum,
    )


def _weights(module):
    return [p.detach().clone() for p in module.parameters()]


def test_the_module_holds_the_average_and_training_goes_on_from_the_raw_weights():
    """Between epochs the module holds the moving average of every update's weights.

    The raw weights train on as they would without an average: the average
    changes what is kept, not the path of training.
    """
    momentum, batch_size, n_epochs = 0.9, 2, 3
    averaged, plain = _fitted_module(), _fitted_module()
    trainer = _trainer(averaged, momentum)
    reference = _trainer(plain, 0.0)

    # The weights after each optimiser step of the run without an average.
    raw_after_step = []
    step = reference.optimizer.step

    def recording_step(*args, **kwargs):
        result = step(*args, **kwargs)
        raw_after_step.append(_weights(plain))
        return result

    reference.optimizer.step = recording_step
    order = np.arange(6)
    for _ in range(n_epochs):
        trainer.train_epoch(order, batch_size)
        reference.train_epoch(order, batch_size)

        expected = [w.clone() for w in raw_after_step[0]]
        for weights in raw_after_step[1:]:
            expected = [momentum * e + (1.0 - momentum) * w for e, w in zip(expected, weights)]
        for held, want in zip(_weights(averaged), expected):
            torch.testing.assert_close(held, want, rtol=1e-10, atol=1e-12)
        # The average is not the raw weights, which went on training alone.
        assert not all(torch.equal(a, b) for a, b in zip(_weights(averaged), _weights(plain)))
    assert len(raw_after_step) == n_epochs * 3
    # The next epoch starts from the raw weights, not from the average.
    trainer._load_raw_weights()
    for raw, want in zip(_weights(averaged), _weights(plain)):
        torch.testing.assert_close(raw, want, rtol=1e-10, atol=1e-12)


def test_zero_momentum_keeps_the_raw_weights():
    module = _fitted_module()
    trainer = _trainer(module, 0.0)
    trainer.train_epoch(np.arange(6), 2)
    assert trainer._average is None and trainer._raw is None


@pytest.mark.slow
@pytest.mark.parametrize("Estimator", [GRUSequenceRegressor, TanhSequenceRegressor])
def test_the_fitted_model_differs_with_and_without_an_average_and_is_reproducible(Estimator):
    X = _walks(length=40)
    fits = {}
    for momentum in (0.0, 0.995, 0.995):
        model = Estimator(
            hidden_size=5, max_iter=6, window_length=10, random_state=3, ema_momentum=momentum
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            prediction = model.fit(X).predict(X)
        fits.setdefault(momentum, []).append(prediction)
    np.testing.assert_array_equal(*fits[0.995])
    assert not np.allclose(fits[0.0][0], fits[0.995][0])


def test_default_is_documented_value():
    assert GRUSequenceRegressor().get_params()["ema_momentum"] == 0.995
    assert TanhSequenceRegressor().get_params()["ema_momentum"] == 0.995


@pytest.mark.parametrize("momentum", [1.0, -0.1, 1.5])
def test_momentum_outside_zero_one_is_refused_naming_the_parameter(momentum):
    with pytest.raises(ValueError, match="ema_momentum"):
        GRUSequenceRegressor(ema_momentum=momentum, max_iter=1).fit(_walks())


def test_a_diverging_fit_with_an_average_keeps_the_previous_model():
    X = _walks()
    model = GRUSequenceRegressor(hidden_size=4, max_iter=2, random_state=0, warm_start=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(X)
    before = copy.deepcopy(model.module_.state_dict())
    model.set_params(learning_rate_init=1e30, max_grad_norm=None, learning_rate="constant")
    with pytest.raises(ValueError, match="diverged"):
        model.fit(X * 1e20)
    for key, value in model.module_.state_dict().items():
        torch.testing.assert_close(value, before[key])
