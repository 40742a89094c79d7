"""The fast paths of the torch core against the plain formulations they replace.

The hand-written backward of the reset-before GRU, the folded generation
stepper and the trainer's unmasked loss are each checked against the
straightforward computation: autograd of the equations, stepping the network
one frame at a time, and the masked loss.
"""

import itertools

import numpy as np
import pytest
import torch

from skgru._nn import devices, training
from skgru._nn.network import SequenceNetwork
from skgru._nn.paper_gru import PaperGRU, _ResetBeforeRecurrence
from skgru._nn.stepper import Stepper

# ---------------------------------------- the reset-before GRU's backward


def test_hand_written_backward_passes_gradcheck():
    gen = torch.Generator().manual_seed(0)
    T, B, H = 5, 3, 4

    def tensor(*shape, scale=0.8):
        return (torch.randn(*shape, generator=gen, dtype=torch.float64) * scale).requires_grad_()

    inputs = (tensor(T, B, 3 * H), tensor(B, H), tensor(2 * H, H), tensor(H, H))
    assert torch.autograd.gradcheck(_ResetBeforeRecurrence.apply, inputs)


def _eager_paper_gru(layers, x, h0):
    """The paper's equations as a plain autograd loop, layer by layer."""
    last = []
    for i, layer in enumerate(layers):
        H = layer.hidden_size
        h = h0[i]
        states = []
        for t in range(x.shape[1]):
            a = torch.nn.functional.linear(x[:, t], layer.weight_ih, layer.bias_ih)
            z = torch.sigmoid(a[:, :H] + h @ layer.weight_hh_zr[:H].t())
            r = torch.sigmoid(a[:, H : 2 * H] + h @ layer.weight_hh_zr[H:].t())
            candidate = torch.tanh(a[:, 2 * H :] + (r * h) @ layer.weight_hh_h.t())
            h = (1 - z) * h + z * candidate
            states.append(h)
        x = torch.stack(states, dim=1)
        last.append(h)
    return x, torch.stack(last)


@pytest.mark.parametrize("num_layers", [1, 2, 3])
def test_paper_gru_gradients_equal_autograd_of_the_equations(num_layers):
    gru = PaperGRU(3, 4, num_layers).double()
    gen = torch.Generator().manual_seed(num_layers)
    with torch.no_grad():
        for p in gru.parameters():
            p.copy_(torch.rand(p.shape, generator=gen, dtype=torch.float64) * 1.4 - 0.7)
    x = torch.randn(2, 7, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    h0 = torch.randn(num_layers, 2, 4, generator=gen, dtype=torch.float64, requires_grad=True)
    weights = torch.randn(2, 7, 4, generator=gen, dtype=torch.float64)
    inputs = [x, h0, *gru.parameters()]

    states, h_n = gru(x, h0)
    fast = torch.autograd.grad((states * weights).sum() + h_n.square().sum(), inputs)
    ref_states, ref_h_n = _eager_paper_gru(gru.layers, x, h0)
    ref = torch.autograd.grad((ref_states * weights).sum() + ref_h_n.square().sum(), inputs)

    torch.testing.assert_close(states, ref_states, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(h_n, ref_h_n, rtol=1e-12, atol=1e-12)
    for got, expected in zip(fast, ref):
        torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-12)
    if num_layers == 1:
        # The whole stack, parameters included, against finite differences.
        assert torch.autograd.gradcheck(lambda x, h0: gru(x, h0), (x, h0))


def test_paper_gru_handles_an_empty_sequence_and_float32():
    gru = PaperGRU(2, 3, 2)
    states, h_n = gru(torch.zeros(4, 0, 2))
    assert states.shape == (4, 0, 3) and h_n.shape == (2, 4, 3)
    out, _ = gru(torch.randn(4, 6, 2))
    out.sum().backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in gru.parameters())


# ------------------------------------------------------- the generation stepper


def _stepped_reference(module, seeds, n_steps, noise):
    """Generation as the plain loop: step the network, feed each output back."""
    with torch.no_grad():
        y, h = module(seeds)
        frame = y[:, -1:]
        frames = []
        for t in range(n_steps):
            if noise is not None:
                frame = frame + noise[t][:, None]
            frames.append(frame[:, 0])
            if t + 1 < n_steps:
                frame, h = module(frame, h)
        return torch.stack(frames, dim=1).numpy()


def _replay(noise):
    """``noise(k)`` handing out the rows of ``noise`` in order, as drawn noise would come."""
    drawn = iter(range(noise.shape[0]))
    return lambda k: noise[[next(drawn) for _ in range(k)]]


CONFIGS = [
    pytest.param(
        cell,
        reset_after,
        residual,
        layers,
        differences,
        id=f"{name}-res{residual}-L{layers}"
        + {False: "", True: "-diff", "only": "-changes"}[differences],
    )
    for (name, cell, reset_after), residual, layers, differences in itertools.product(
        [("gru", "gru", True), ("paper", "gru", False), ("tanh", "tanh", True)],
        [False, True, "reverting"],
        [1, 2],
        [False, True, "only"],
    )
]


@pytest.mark.parametrize("cell, reset_after, residual, layers, differences", CONFIGS)
@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noisy"])
@pytest.mark.parametrize("batch", [4, 1])
def test_stepper_equals_stepping_the_network(
    cell, reset_after, residual, layers, differences, noisy, batch
):
    # "reverting": a residual network whose frames revert toward a mean.
    reverting = residual == "reverting"
    net = SequenceNetwork(
        cell,
        3,
        5,
        3,
        num_layers=layers,
        reset_after=reset_after,
        residual=bool(residual),
        input_differences=differences,
        mean_reversion=0.2 if reverting else 0.0,
    ).double()
    net.reset_parameters(devices.make_generator(0))
    # A residual network's readout starts at zero; the frames must depend on
    # the state, or what the stepper carries from step to step goes untested.
    generator = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for p in net.readout.parameters():
            p.copy_(0.5 * torch.randn(p.shape, generator=generator, dtype=p.dtype))
    net.output_offset.copy_(torch.tensor([0.1, -0.2, 0.3]))
    net.output_scale.copy_(torch.tensor([0.5, 2.0, 1.5]))
    if reverting:
        net.input_offset.copy_(torch.tensor([1.0, -2.0, 0.5]))
    rng = np.random.RandomState(0)
    seeds = torch.tensor(rng.normal(size=(batch, 6, 3)))
    n_steps = 10
    noise = torch.tensor(rng.normal(scale=0.3, size=(n_steps, batch, 3))) if noisy else None
    expected = _stepped_reference(net, seeds, n_steps, noise)
    with torch.no_grad():
        y, h = net(seeds)
    if differences:
        # The network's state also holds its last input; the stepper is handed it.
        h, last_input = h
        np.testing.assert_array_equal(last_input[:, 0].numpy(), seeds[:, -1].numpy())
    stepper = Stepper(net)
    for chunk_length in (1000, 3, 1):
        got = stepper.run(
            h,
            y[:, -1],
            n_steps,
            previous_frame=seeds[:, -1],
            chunk_length=chunk_length,
            noise=_replay(noise) if noisy else None,
        )
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
    # The state handed in is left as it was.
    with torch.no_grad():
        after = net(seeds)[1]
        np.testing.assert_array_equal(h.numpy(), (after[0] if differences else after).numpy())


def test_the_stepper_asks_for_the_frame_before_the_first_where_it_needs_it():
    net = SequenceNetwork("gru", 3, 5, 3, residual=True).double()
    h = torch.zeros(1, 2, 5, dtype=torch.float64)
    with pytest.raises(ValueError, match="previous_frame is needed"):
        Stepper(net).run(h, torch.zeros(2, 3, dtype=torch.float64), 4)


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_sample_in_several_batches_equals_one_seed_at_a_time():
    from skgru import GRUSequenceRegressor

    rng = np.random.RandomState(0)
    model = GRUSequenceRegressor(hidden_size=5, max_iter=3, random_state=0)
    model.fit(rng.normal(size=(4, 12, 3)))
    # 130 seeds: three inference batches, written straight into the result.
    X = rng.normal(size=(130, 5, 3))
    together = model.sample(X, 6)
    # Two lengths interleaved: each batch's rows are scattered in the result.
    ragged = [rng.normal(size=(4 + i % 2, 3)) for i in range(70)]
    ragged_together = model.sample(ragged, 6)
    for i in (0, 63, 64, 129):
        np.testing.assert_allclose(model.sample(X[i : i + 1], 6)[0], together[i], rtol=1e-10)
    for i in (0, 1, 68, 69):
        np.testing.assert_allclose(
            model.sample(ragged[i][None], 6)[0], ragged_together[i], rtol=1e-10
        )


# ------------------------------------------------- the trainer's unmasked loss


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize(
    "cell, residual, noise",
    [("gru", False, 0.0), ("tanh", False, 0.3), ("gru", True, 0.3), ("gru", "reverting", 0.3)],
)
@pytest.mark.parametrize("padded", [False, True], ids=["complete", "padded"])
def test_fast_batch_loss_equals_the_masked_formula(dtype, cell, residual, noise, padded):
    rng = np.random.RandomState(0)
    width = 3 if residual else 2
    inputs, targets = rng.normal(size=(5, 6, 3)), rng.normal(size=(5, 6, width))
    mask = np.ones((5, 6))
    if padded:
        mask[3, 4:] = 0.0  # sample 3 ends two steps early, sample 0 one step
        mask[0, 5:] = 0.0
    reversion = 0.3 if residual == "reverting" else 0.0
    net = SequenceNetwork(cell, 3, 4, width, residual=bool(residual), mean_reversion=reversion).to(
        dtype
    )
    net.reset_parameters(devices.make_generator(0))
    if reversion:
        # The trainer's targets must be relative to the reverted input.
        net.input_offset.copy_(torch.tensor([2.0, -1.0, 0.5]))
    net.output_offset.copy_(torch.linspace(-1.0, 2.0, width))
    net.output_scale.copy_(torch.linspace(0.5, 3.0, width))

    def trainer():
        return training.Trainer(
            net,
            inputs,
            targets,
            mask,
            optimizer=training.make_optimizer(net, learning_rate=0.1),
            max_grad_norm=None,
            input_noise=noise,
            generator=devices.make_generator(0),
        )

    index = np.array([3, 0, 4]) if padded else np.array([4, 1, 2])
    loss, weight = trainer().batch_loss(index, noise=True)
    fast_grads = torch.autograd.grad(loss, list(net.parameters()))
    # The loss as the network computes it, with the mask, on the same noise.
    slow = trainer()
    # Cut after the last real step of the batch, as the trainer cuts.
    length = max(int(np.flatnonzero(mask[i]).max()) + 1 for i in index)
    x, y, m = (torch.tensor(a[index, :length], dtype=dtype) for a in (inputs, targets, mask))
    if noise:
        x = x + noise * torch.randn(x.shape, generator=slow.generator, dtype=x.dtype)
    out, _ = net(x)
    error = (out - y) / net.output_scale
    masked = (error**2 * m.unsqueeze(-1)).sum() / (m.sum() * y.shape[-1])
    masked_grads = torch.autograd.grad(masked, list(net.parameters()))
    assert float(weight) == mask[index].sum() * width
    tol = 1e-12 if dtype == torch.float64 else 1e-6
    assert loss.item() == pytest.approx(masked.item(), rel=tol)
    for a, b in zip(fast_grads, masked_grads):
        torch.testing.assert_close(a, b, rtol=tol, atol=tol)


def test_standardised_targets_follow_the_output_buffers():
    """The trainer standardises with the buffers the network has when it is built."""
    rng = np.random.RandomState(1)
    inputs, targets = rng.normal(size=(4, 5, 2)), rng.normal(size=(4, 5, 1))
    net = SequenceNetwork("tanh", 2, 3, 1).double()
    net.reset_parameters(devices.make_generator(0))

    def trainer():
        return training.Trainer(
            net,
            inputs,
            targets,
            np.ones((4, 5)),
            optimizer=training.make_optimizer(net, learning_rate=0.1),
            max_grad_norm=None,
            input_noise=0.0,
            generator=devices.make_generator(0),
        )

    index = np.arange(4)
    before = trainer().batch_loss(index)[0].item()
    # A new standardisation (as a new fit sets): a trainer built now follows it.
    net.output_scale.fill_(2.0)
    net.output_offset.fill_(0.5)
    x, y = torch.tensor(inputs), torch.tensor(targets)
    with torch.no_grad():
        expected = (((net(x)[0] - y) / 2.0) ** 2).mean().item()
    assert trainer().batch_loss(index)[0].item() == pytest.approx(expected, rel=1e-12)
    assert expected != pytest.approx(before)


# ------------------------------------------------------------ input differences


def test_networks_pickled_before_input_differences_load_without_them():
    import pickle

    network = SequenceNetwork("gru", 2, 3, 2)
    del network.__dict__["input_differences"]
    loaded = pickle.loads(pickle.dumps(network))
    assert loaded.input_differences is False
    assert loaded.config["input_differences"] is False and loaded.config["input_size"] == 2


def test_networks_pickled_before_changes_only_load_with_frames_and_changes():
    import pickle

    network = SequenceNetwork("gru", 2, 3, 2, input_differences=True)
    del network.__dict__["changes_only"]
    loaded = pickle.loads(pickle.dumps(network))
    assert loaded.config["input_differences"] is True and loaded.config["input_size"] == 2


@pytest.mark.parametrize("cell", ["gru", "tanh"])
@pytest.mark.parametrize("differences, width", [(True, 6), ("only", 3)])
def test_a_network_with_input_differences_rebuilds_from_its_config(cell, differences, width):
    network = SequenceNetwork(cell, 3, 4, 3, residual=True, input_differences=differences)
    rebuilt = SequenceNetwork(**network.config)
    assert rebuilt.rnn.input_size == width and rebuilt.config == network.config
    assert rebuilt.config["input_differences"] == differences
    rebuilt.load_state_dict(network.state_dict())
    x = torch.randn(2, 5, 3)
    torch.testing.assert_close(rebuilt(x)[0], network(x)[0])
