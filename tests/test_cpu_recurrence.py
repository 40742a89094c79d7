"""The hand-written CPU recurrences of ``nn.GRU`` and ``nn.RNN`` against torch's own."""

import pytest
import torch
from torch import nn

from skgru._nn.cpu_recurrence import run_recurrent, uses_hand_written_backward
from skgru._nn.network import SequenceNetwork

LAYERS = {"gru": nn.GRU, "tanh": nn.RNN}


def _gru(num_layers, seed=0, kind="gru", **kwargs):
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return LAYERS[kind](3, 5, num_layers, batch_first=True, **kwargs).double()


def _inputs(n_steps, num_layers, seed=1):
    gen = torch.Generator().manual_seed(seed)
    x = torch.randn(4, n_steps, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    h0 = torch.randn(num_layers, 4, 5, generator=gen, dtype=torch.float64, requires_grad=True)
    return x, h0


def _gradients(gru, x, h0, outputs):
    states, h_n = outputs
    # Weights on every output, so that each step's and the last state's
    # gradients matter, and no two steps get the same one.
    steps = torch.arange(1, states.shape[1] + 1, dtype=states.dtype)[None, :, None]
    loss = (states * steps).sum() + (h_n**2).sum()
    tensors = [x, h0, *gru.parameters()]
    return torch.autograd.grad(loss, tensors)


@pytest.mark.parametrize("kind", ["gru", "tanh"])
@pytest.mark.parametrize("num_layers", [1, 2])
@pytest.mark.parametrize("n_steps", [1, 7])
def test_outputs_and_gradients_equal_torch(kind, num_layers, n_steps):
    gru = _gru(num_layers, kind=kind)
    x, h0 = _inputs(n_steps, num_layers)
    assert uses_hand_written_backward(gru, x)
    expected = gru(x, h0)
    got = run_recurrent(gru, x, h0)
    torch.testing.assert_close(got[0], expected[0], rtol=0, atol=1e-12)
    torch.testing.assert_close(got[1], expected[1], rtol=0, atol=1e-12)
    for g, e in zip(_gradients(gru, x, h0, got), _gradients(gru, x, h0, expected)):
        torch.testing.assert_close(g, e, rtol=0, atol=1e-10)


@pytest.mark.parametrize("kind", ["gru", "tanh"])
def test_no_initial_state_starts_from_zeros(kind):
    gru = _gru(2, kind=kind)
    x, _ = _inputs(6, 2)
    expected = gru(x)
    got = run_recurrent(gru, x)
    torch.testing.assert_close(got[0], expected[0], rtol=0, atol=1e-12)
    torch.testing.assert_close(got[1], expected[1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["gru", "tanh"])
def test_backward_passes_gradcheck(kind):
    gru = _gru(1, kind=kind)
    x, h0 = _inputs(5, 1)
    assert torch.autograd.gradcheck(lambda a, b: run_recurrent(gru, a, b)[0], (x, h0))
    assert torch.autograd.gradcheck(lambda a, b: run_recurrent(gru, a, b)[1], (x, h0))


@pytest.mark.parametrize("kind", ["gru", "tanh"])
def test_float32_matches_torch_to_rounding(kind):
    gru = _gru(1, kind=kind).float()
    x = torch.randn(8, 50, 3, generator=torch.Generator().manual_seed(2))
    torch.testing.assert_close(run_recurrent(gru, x)[0], gru(x)[0], rtol=1e-5, atol=1e-6)


def test_other_configurations_are_left_to_torch():
    x = torch.zeros(2, 3, 3, dtype=torch.float64)
    assert uses_hand_written_backward(_gru(1), x)
    for kwargs in ({"bidirectional": True}, {"bias": False}, {"dropout": 0.5}):
        gru = _gru(2, **kwargs)
        assert not uses_hand_written_backward(gru, x)
        # And run_gru is then torch's own call.
        torch.testing.assert_close(run_recurrent(gru.eval(), x)[0], gru(x)[0], rtol=0, atol=0)
    assert not uses_hand_written_backward(nn.GRU(3, 5, batch_first=False).double(), x)
    assert uses_hand_written_backward(_gru(1, kind="tanh"), x)
    relu = nn.RNN(3, 5, nonlinearity="relu", batch_first=True).double()
    assert not uses_hand_written_backward(relu, x)
    torch.testing.assert_close(run_recurrent(relu, x)[0], relu(x)[0], rtol=0, atol=0)
    assert not uses_hand_written_backward(nn.LSTM(3, 5, batch_first=True).double(), x)
    meta = torch.zeros(2, 3, 3, device="meta")
    assert not uses_hand_written_backward(_gru(1), meta)


@pytest.mark.parametrize("cell", ["gru", "tanh"])
def test_the_network_runs_its_layers_through_it(cell):
    # A SequenceNetwork gives what its torch layer gives.
    network = SequenceNetwork(cell, 3, 5, 3, num_layers=2, reset_after=True).double()
    x, _ = _inputs(6, 2)
    states, h_n = network.rnn(x)
    out, got_h = network.standardised(x)
    torch.testing.assert_close(out, network.readout(states), rtol=0, atol=1e-12)
    torch.testing.assert_close(got_h, h_n, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["gru", "tanh"])
def test_inference_is_torchs_own_forward(kind):
    # Without gradients nothing is recorded: torch's forward, its memory.
    gru = _gru(1, kind=kind)
    x, h0 = _inputs(6, 1)
    with torch.no_grad():
        assert not uses_hand_written_backward(gru, x)
        got = run_recurrent(gru, x, h0)
        expected = gru(x, h0)
    torch.testing.assert_close(got[0], expected[0], rtol=0, atol=0)
