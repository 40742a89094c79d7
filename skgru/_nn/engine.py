"""Training, inference and generation loops over a :class:`SequenceNetwork`.

Everything here speaks numpy at its boundary and torch inside, so the
estimators never handle tensors, optimisers or devices themselves.
"""

import copy
import math
import os
from contextlib import contextmanager

import numpy as np
import torch

from .stepper import Stepper

TORCH_DTYPES = {"float32": torch.float32, "float64": torch.float64}


class DivergenceError(ValueError):
    """The training loss became NaN or infinite."""


@contextmanager
def torch_threads(n_threads):
    """Run the block with ``n_threads`` intra-op torch threads, then restore.

    ``None`` leaves torch's setting alone; ``-1`` means one per CPU core.
    """
    if n_threads is None:
        yield
        return
    previous = torch.get_num_threads()
    wanted = (os.cpu_count() or 1) if n_threads == -1 else int(n_threads)
    if wanted != previous:
        torch.set_num_threads(wanted)
    try:
        yield
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)


def resolve_device(device):
    """Map the ``device`` parameter to a :class:`torch.device`, or raise ValueError."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(
            f"Unknown device {device!r}; use 'cpu', 'cuda', 'cuda:N' or 'auto'."
        ) from exc
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"device={device!r} was asked for, but CUDA is not available on this "
            "machine; use device='cpu' or device='auto'."
        )
    if resolved.type not in ("cpu", "cuda"):
        raise ValueError(
            f"Unsupported device {device!r}; use 'cpu', 'cuda', 'cuda:N' or 'auto'."
        )
    if resolved.type == "cuda" and resolved.index is not None:
        if resolved.index >= torch.cuda.device_count():
            raise ValueError(
                f"device={device!r} was asked for, but only "
                f"{torch.cuda.device_count()} CUDA device(s) are available."
            )
    return resolved


def make_generator(seed, device=None):
    """A torch generator seeded with ``seed``, independent of global state."""
    gen = torch.Generator(device="cpu" if device is None else device)
    gen.manual_seed(int(seed))
    return gen


def module_device(module):
    return next(module.parameters()).device


def as_float64(module):
    """The module itself if it already computes in float64, else a float64 copy."""
    if next(module.parameters()).dtype == torch.float64:
        return module
    return copy.deepcopy(module).double()


def as_tensor_like(values, like):
    """``values`` (numpy) as a tensor of ``like``'s dtype and device."""
    return torch.as_tensor(values, dtype=like.dtype, device=like.device)


def to_cpu_copy(module):
    """A copy of ``module`` with every tensor on the CPU; the original stays put."""
    return copy.deepcopy(module).cpu()


def device_after_load(device):
    """Where a loaded model goes: the asked-for device if present, else the CPU."""
    if device == "cpu":
        return torch.device("cpu")
    try:
        return resolve_device(device)
    except ValueError:
        return torch.device("cpu")


def snapshot(module):
    """A detached copy of the module's weights, to restore later."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


class Trainer:
    """Adam or SGD with optional gradient clipping over padded, masked minibatches.

    Parameters
    ----------
    module : SequenceNetwork
    inputs, targets : ndarray of shape (n, length, d_in) and (n, length, d_out)
    mask : ndarray of shape (n, length)
        1 where a target is real, 0 on padding and on steps without a target.
    learning_rate, alpha, max_grad_norm : float
        The optimiser's step, its L2 penalty and the gradient-norm clip (None: none).
    solver : {"adam", "sgd"}
        The optimiser; "sgd" uses ``momentum``.
    momentum : float
    input_noise : float
        Standard deviation of Gaussian noise added to the inputs while training.
    generator : torch.Generator
        Source of the input noise and of the rollouts' starting steps.
    rollout_steps : int
        Next-step training only (targets are the inputs one step ahead): each
        training batch also generates this many steps from the model's own
        outputs, from a random step of the window, and adds their error to
        the loss. 0 trains with teacher forcing alone.
    """

    def __init__(
        self,
        module,
        inputs,
        targets,
        mask,
        *,
        learning_rate,
        alpha,
        max_grad_norm,
        input_noise,
        generator,
        optimizer_state=None,
        solver="adam",
        momentum=0.9,
        rollout_steps=0,
    ):
        self.module = module
        self.rollout_steps = int(rollout_steps)
        device = module_device(module)
        dtype = next(module.parameters()).dtype
        # torch.tensor copies, so read-only or memory-mapped input is fine.
        self.inputs = torch.tensor(inputs, dtype=dtype, device=device)
        self.targets = torch.tensor(targets, dtype=dtype, device=device)
        self.mask = torch.tensor(mask, dtype=dtype, device=device)
        # One past the last real target of each sample: batches are cut there.
        has_target = mask > 0
        self.ends = mask.shape[1] - np.argmax(has_target[:, ::-1], axis=1)
        # Samples with a target at every step (the usual case) batch without
        # the mask and without a cut: the same loss in fewer operations.
        self.complete = has_target.all(axis=1)
        self.all_complete = bool(self.complete.all())
        self.n_targets = has_target.sum(axis=1)
        # The loss in standardised units (below) takes a mask of ones and zeros.
        self.binary_mask = bool(np.isin(mask, (0.0, 1.0)).all())
        self._standardised = None  # see _standardised_targets
        self.max_grad_norm = max_grad_norm
        self.input_noise = input_noise
        self.generator = generator
        if solver == "sgd":
            self.optimizer = torch.optim.SGD(
                module.parameters(), lr=learning_rate, momentum=momentum, weight_decay=alpha
            )
        else:
            self.optimizer = torch.optim.Adam(
                module.parameters(), lr=learning_rate, weight_decay=alpha
            )
        if optimizer_state is not None:
            # Keep the optimiser's moments, but honour the current hyper-parameters.
            self.optimizer.load_state_dict(optimizer_state)
            for group in self.optimizer.param_groups:
                group["lr"] = learning_rate
                group["weight_decay"] = alpha
                if solver == "sgd":
                    group["momentum"] = momentum

    def _batch(self, index):
        idx = torch.as_tensor(index, device=self.inputs.device)
        length = int(self.ends[index].max())
        return (
            self.inputs[idx, :length],
            self.targets[idx, :length],
            self.mask[idx, :length],
        )

    def batch_loss(self, index, noise=False):
        """Masked mean squared error of samples ``index``, in standardised units.

        Returns the loss tensor and the number of real target values it averages.
        """
        if self.binary_mask and not (noise and self.rollout_steps):
            return self._standardised_batch_loss(index, noise)
        x, y, m = self._batch(index)
        if noise and self.input_noise:
            eps = torch.randn(x.shape, generator=self.generator, dtype=x.dtype)
            x = x + self.input_noise * eps.to(x.device)
        if noise and self.rollout_steps and x.shape[1] > 1:
            return self._rollout_loss(x, y, m)
        out, _ = self.module(x)
        weight = m.sum() * y.shape[-1]
        error = (out - y) / self.module.output_scale
        return (error**2 * m.unsqueeze(-1)).sum() / weight, weight

    def _standardised_batch_loss(self, index, noise):
        """:meth:`batch_loss` in the readout's own units.

        The network's output is ``offset + scale * readout(h)`` (``+ x`` with
        residual), so the standardised error ``(out - y) / scale`` is the
        readout's own output less standardised targets: the loss is a mean
        squared error there, without mapping the outputs to the targets' units
        and back, in the operations of a hand-written loop. Batches with a
        target at every step (the usual case) need no mask at all.
        """
        idx = torch.as_tensor(index, device=self.inputs.device)
        complete = self.all_complete or bool(self.complete[index].all())
        length = self.inputs.shape[1] if complete else int(self.ends[index].max())
        x = self.inputs[idx, :length]
        if noise and self.input_noise:
            eps = torch.randn(x.shape, generator=self.generator, dtype=x.dtype)
            x = x + self.input_noise * eps.to(x.device)
        network = self.module
        states, _ = network.rnn(x)
        output = network.readout(states)
        if network.residual:
            with torch.no_grad():
                target = self.targets[idx, :length] - network.output_offset - x
                target /= network.output_scale
        else:
            target = self._standardised_targets()[idx, :length]
        if complete:
            return torch.nn.functional.mse_loss(output, target), float(target.numel())
        mask = self.mask[idx, :length].unsqueeze(-1)
        if network.residual:
            target *= mask
        # Padded steps count zero: the standardised targets are zero there.
        weight = float(self.n_targets[index].sum()) * target.shape[-1]
        squared = torch.nn.functional.mse_loss(output * mask, target, reduction="sum")
        return squared / weight, weight

    def _standardised_targets(self):
        """``(targets - output_offset) / output_scale``, zero where the mask is.

        Made once and redone only if a buffer changed.
        """
        offset, scale = self.module.output_offset, self.module.output_scale
        seen = self._standardised
        # The buffers themselves are kept, so "is" cannot match a new tensor.
        if not (seen and seen[0] is offset and seen[1] == offset._version
                and seen[2] is scale and seen[3] == scale._version):
            with torch.no_grad():
                standardised = (self.targets - offset) / scale * self.mask.unsqueeze(-1)
            self._standardised = (offset, offset._version, scale, scale._version,
                                  standardised)
        return self._standardised[4]

    def _rollout_loss(self, x, y, m):
        """Teacher-forced loss plus the loss of a rollout from a random step.

        The rollout starts at step ``p``: its first input is the prediction of
        ``x[p]`` made from the real frames before it, and each output is fed
        back, so the model learns to correct its own errors rather than only
        the real frames' (exposure bias).
        """
        length = x.shape[1]
        k = min(self.rollout_steps, length - 1)
        p = int(torch.randint(1, length - k + 1, (1,), generator=self.generator))
        head, h = self.module(x[:, :p])
        tail, _ = self.module(x[:, p:], h)
        frame, free = head[:, -1:], []
        for _ in range(k):
            frame, h = self.module(frame, h)
            free.append(frame)
        out = torch.cat([head, tail, *free], dim=1)
        target = torch.cat([y, y[:, p : p + k]], dim=1)
        mask = torch.cat([m, m[:, p : p + k]], dim=1)
        weight = mask.sum() * y.shape[-1]
        error = (out - target) / self.module.output_scale
        return (error**2 * mask.unsqueeze(-1)).sum() / weight, weight

    def train_epoch(self, order, batch_size):
        """One pass over the samples in ``order``; returns the mean loss."""
        module = self.module
        module.train()
        total, count = 0.0, 0.0
        for start in range(0, len(order), batch_size):
            loss, weight = self.batch_loss(order[start : start + batch_size], noise=True)
            value = loss.item()
            if not math.isfinite(value):
                raise DivergenceError("loss is not finite")
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if self.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(module.parameters(), self.max_grad_norm)
            self.optimizer.step()
            total += value * float(weight)
            count += float(weight)
        # A finite loss can still be followed by a step to non-finite weights;
        # one check over all of them costs three operations, not two a tensor.
        weights = torch.cat([p.detach().reshape(-1) for p in module.parameters()])
        if not bool(torch.isfinite(weights).all()):
            raise DivergenceError("weights are not finite")
        return total / count

    def predict_train_dtype(self, index, batch_size):
        """Outputs for samples ``index`` with the current weights (numpy)."""
        self.module.eval()
        parts = []
        with torch.no_grad():
            for start in range(0, len(index), batch_size):
                x, _, _ = self._batch(index[start : start + batch_size])
                out, _ = self.module(x)
                full = torch.zeros(
                    (x.shape[0], self.inputs.shape[1], out.shape[-1]),
                    dtype=out.dtype,
                    device=out.device,
                )
                full[:, : out.shape[1]] = out
                parts.append(full.cpu().numpy())
        return np.concatenate(parts, axis=0)


def forward_chunked(module, X, *, batch_size, chunk_length):
    """Outputs at every step of the padded sequences ``X`` (float64 numpy).

    Sequences go through in batches of ``batch_size`` and time in chunks of
    ``chunk_length`` with the state carried over, so torch's memory is
    bounded by batch x chunk whatever the sequence length. Padding sits after
    the last real step and the network is causal, so padded steps never
    change a real step's output.
    """
    device = module_device(module)
    dtype = next(module.parameters()).dtype
    n, length, _ = X.shape
    out = None
    module.eval()
    with torch.no_grad():
        for start in range(0, n, batch_size):
            h = None
            stop = min(start + batch_size, n)
            for t0 in range(0, length, chunk_length):
                x = torch.tensor(
                    X[start:stop, t0 : t0 + chunk_length], dtype=dtype, device=device
                )
                y, h = module(x, h)
                if out is None:
                    out = np.empty((n, length, y.shape[-1]), dtype=np.float64)
                out[start:stop, t0 : t0 + x.shape[1]] = y.cpu().numpy()
    return out


def generate(module, seeds, lengths, n_steps, *, noise_std, generator, batch_size,
             chunk_length):
    """Run each seed, then feed each output back as the next input.

    The seeds run through ``module`` in chunks; the generated steps run in
    :class:`~skgru._nn.stepper.Stepper`, which folds the readout into the
    next step's input projection.

    Parameters
    ----------
    seeds : ndarray of shape (n, max_length, d)
    lengths : ndarray of shape (n,)
    n_steps : int
    noise_std : ndarray of shape (d,) or None
        Gaussian noise added to each generated frame before it is fed back.
    generator : torch.Generator or None

    Returns
    -------
    ndarray of shape (n, n_steps, d), float64
    """
    device = module_device(module)
    dtype = next(module.parameters()).dtype
    n = seeds.shape[0]
    d = seeds.shape[2]
    result = np.empty((n, n_steps, d), dtype=np.float64)
    noise_scale = None
    if noise_std is not None:
        noise_scale = torch.as_tensor(noise_std, dtype=dtype)
    module.eval()
    stepper = Stepper(module)
    with torch.no_grad():
        # Seeds of one length share a batch, so each state is taken at its own end.
        for length in np.unique(lengths):
            members = np.flatnonzero(lengths == length)
            for start in range(0, len(members), batch_size):
                rows = members[start : start + batch_size]
                h = None
                for t0 in range(0, int(length), chunk_length):
                    t1 = min(t0 + chunk_length, int(length))
                    x = torch.tensor(seeds[rows, t0:t1], dtype=dtype, device=device)
                    y, h = module(x, h)
                noise = None
                if noise_scale is not None:
                    noise = _frame_noise(noise_scale, len(rows), generator, device)
                contiguous = rows[-1] - rows[0] + 1 == len(rows)
                frames = stepper.run(
                    h, y[:, -1], n_steps, noise=noise, chunk_length=chunk_length,
                    # Written in place where the rows are a slice: no second copy.
                    out=result[rows[0] : rows[-1] + 1] if contiguous else None,
                )
                if not contiguous:
                    result[rows] = frames
    return result


def _frame_noise(scale, batch, generator, device):
    """``noise(k)``: Gaussian noise of ``k`` frames, shape (k, batch, d), times ``scale``."""

    def noise(k):
        eps = torch.randn((k, batch, scale.shape[0]), generator=generator, dtype=scale.dtype)
        return (eps * scale).to(device)

    return noise
