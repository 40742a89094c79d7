"""The benchmark command at tiny sizes, and the fast paths it measures.

The benchmark itself asserts nothing about speed (speed is measured by
``python -m benchmarks.run``, as ratios within one run); here it only has to
run and write complete results. The fast paths (the hand-written backward of
the reset-before GRU, the folded generation stepper, the trainer's unmasked
loss) are checked against the plain formulations they replace.
"""

import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from skgru._nn import engine
from skgru._nn.network import SequenceNetwork
from skgru._nn.paper_gru import PaperGRU, _ResetBeforeRecurrence
from skgru._nn.stepper import Stepper

PROJECT_ROOT = Path(__file__).resolve().parents[1]
if str(PROJECT_ROOT) not in sys.path:
    # The benchmarks live beside the package, not inside it.
    sys.path.insert(0, str(PROJECT_ROOT))


# ------------------------------------------------------------ the benchmark


@pytest.fixture(scope="module")
def quick_results(tmp_path_factory):
    pytest.importorskip("skorch", reason="the benchmarks compare with skorch")
    from benchmarks import run

    out = tmp_path_factory.mktemp("benchmarks")
    assert run.main(["--quick", "--out", str(out)]) == 0
    return json.loads((out / "benchmarks.json").read_text()), (out / "benchmarks.md").read_text()


def _finite_positive(value):
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def test_quick_run_records_every_timing(quick_results):
    result, _ = quick_results
    assert result["mode"] == "quick"
    env = result["environment"]
    assert env["torch_threads"] >= 1 and env["logical_cpus"] >= 1
    assert env["versions"]["torch"] and env["versions"]["skgru"]
    timings = result["timings"]
    assert set(timings) == {"fit", "sample", "long_sequence", "threads_and_dtype", "grid_search"}
    expected_fit = {
        f"{who} {cell}" for who in ("skgru", "torch loop", "skorch") for cell in ("gru", "tanh")
    } | {"skgru gru reset_after=False", "torch loop reset-before gru, autograd per step"}
    for workload in ("W1", "W2"):
        assert expected_fit <= set(timings["fit"][workload])
    assert set(timings["sample"]) == {"batch 1", "batch 4"}
    groups = [timings["fit"]["W1"], timings["fit"]["W2"], *timings["sample"].values(),
              timings["long_sequence"], timings["threads_and_dtype"], timings["grid_search"]]
    for group in groups:
        for case in group.values():
            assert len(case["wall"]) == result["sizes"]["repeats"]
            assert all(_finite_positive(t) for t in case["wall"])
            assert all(math.isfinite(t) and t >= 0 for t in case["cpu"])
            assert _finite_positive(case["wall_median"])
    assert all(_finite_positive(v) for v in result["gemm_peak_flops"].values())


def test_quick_run_derives_ratios_targets_and_memory(quick_results):
    result, table = quick_results
    assert len(result["rows"]) >= 20
    for row in result["rows"]:
        assert _finite_positive(row["ratio"]), row
        assert _finite_positive(row["value"]) and _finite_positive(row["baseline_value"])
    names = [t["target"] for t in result["targets"]]
    for expected in ("W1 gru: skgru fit / torch loop", "W2 tanh: skgru fit / torch loop",
                     "W1 gru: skgru fit / skorch fit", "W1: reset_after=False / reset_after=True",
                     "W2: reset_after=False / reset_after=True",
                     "W3 batch 1: skgru sample, us per step",
                     "W3 batch 1: stepping nn.GRU / skgru sample",
                     "GridSearchCV W1: n_jobs=2 / n_jobs=1"):
        assert expected in names
    for t in result["targets"]:
        assert isinstance(t["met"], bool) and math.isfinite(t["value"])
        assert t["met"] == (t["value"] <= t["limit"] if t["better"] == "lower"
                            else t["value"] >= t["limit"])
    assert {m["kind"] for m in result["memory"]} == {"predict", "sample"}
    for m in result["memory"]:
        assert m["output_bytes"] == m["n_sequences"] * m["length"] * 49 * 8
        assert m["peak_above_start_bytes"] >= 0 and m["working_bytes"] >= 0
    # The table shows every row and every target, with the machine above it.
    assert "| section | measurement |" in table and "## Targets" in table
    assert any(line.startswith("- machine:") and result["environment"]["cpu"] in line
               for line in table.splitlines())
    for name in names:
        assert name in table
    assert table.count("\n| W1 fit |") == sum(r["section"] == "W1 fit" for r in result["rows"])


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
    pytest.param(cell, reset_after, residual, layers, id=f"{name}-res{residual}-L{layers}")
    for (name, cell, reset_after), residual, layers in itertools.product(
        [("gru", "gru", True), ("paper", "gru", False), ("tanh", "tanh", True)],
        [False, True], [1, 2])
]


@pytest.mark.parametrize("cell, reset_after, residual, layers", CONFIGS)
@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noisy"])
@pytest.mark.parametrize("batch", [4, 1])
def test_stepper_equals_stepping_the_network(cell, reset_after, residual, layers, noisy,
                                             batch):
    net = SequenceNetwork(cell, 3, 5, 3, num_layers=layers, reset_after=reset_after,
                          residual=residual).double()
    net.reset_parameters(engine.make_generator(0))
    net.output_offset.copy_(torch.tensor([0.1, -0.2, 0.3]))
    net.output_scale.copy_(torch.tensor([0.5, 2.0, 1.5]))
    rng = np.random.RandomState(0)
    seeds = torch.tensor(rng.normal(size=(batch, 6, 3)))
    n_steps = 10
    noise = torch.tensor(rng.normal(scale=0.3, size=(n_steps, batch, 3))) if noisy else None
    expected = _stepped_reference(net, seeds, n_steps, noise)
    with torch.no_grad():
        y, h = net(seeds)
    stepper = Stepper(net)
    for chunk_length in (1000, 3, 1):
        got = stepper.run(h, y[:, -1], n_steps, chunk_length=chunk_length,
                          noise=_replay(noise) if noisy else None)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
    # The state handed in is left as it was.
    with torch.no_grad():
        np.testing.assert_array_equal(h.numpy(), net(seeds)[1].numpy())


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
            model.sample(ragged[i][None], 6)[0], ragged_together[i], rtol=1e-10)


# ------------------------------------------------- the trainer's unmasked loss


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("cell, residual, noise", [("gru", False, 0.0), ("tanh", False, 0.3),
                                                   ("gru", True, 0.3)])
@pytest.mark.parametrize("padded", [False, True], ids=["complete", "padded"])
def test_fast_batch_loss_equals_the_masked_formula(dtype, cell, residual, noise, padded):
    rng = np.random.RandomState(0)
    width = 3 if residual else 2
    inputs, targets = rng.normal(size=(5, 6, 3)), rng.normal(size=(5, 6, width))
    mask = np.ones((5, 6))
    if padded:
        mask[3, 4:] = 0.0  # sample 3 ends two steps early, sample 0 one step
        mask[0, 5:] = 0.0
    net = SequenceNetwork(cell, 3, 4, width, residual=residual).to(dtype)
    net.reset_parameters(engine.make_generator(0))
    net.output_offset.copy_(torch.linspace(-1.0, 2.0, width))
    net.output_scale.copy_(torch.linspace(0.5, 3.0, width))

    def trainer():
        return engine.Trainer(net, inputs, targets, mask, learning_rate=0.1, alpha=0.0,
                              max_grad_norm=None, input_noise=noise,
                              generator=engine.make_generator(0))

    index = np.array([3, 0, 4]) if padded else np.array([4, 1, 2])
    loss, weight = trainer().batch_loss(index, noise=True)
    fast_grads = torch.autograd.grad(loss, list(net.parameters()))
    # The loss as the network computes it, with the mask, on the same noise.
    slow = trainer()
    x, y, m = slow._batch(index)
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
    rng = np.random.RandomState(1)
    inputs, targets = rng.normal(size=(4, 5, 2)), rng.normal(size=(4, 5, 1))
    net = SequenceNetwork("tanh", 2, 3, 1).double()
    net.reset_parameters(engine.make_generator(0))
    trainer = engine.Trainer(net, inputs, targets, np.ones((4, 5)), learning_rate=0.1,
                             alpha=0.0, max_grad_norm=None, input_noise=0.0,
                             generator=engine.make_generator(0))
    index = np.arange(4)
    before = trainer.batch_loss(index)[0].item()
    # Changed in place (warm start, a new standardisation): the loss follows.
    net.output_scale.fill_(2.0)
    net.output_offset.fill_(0.5)
    x, y, _ = trainer._batch(index)
    with torch.no_grad():
        expected = (((net(x)[0] - y) / 2.0) ** 2).mean().item()
    assert trainer.batch_loss(index)[0].item() == pytest.approx(expected, rel=1e-12)
    assert expected != pytest.approx(before)
