"""Inference over whole sequences: chunked forward passes and closed-loop generation.

Both run without gradients and in bounded memory: sequences go through in
batches, and time in chunks with the recurrent state carried over.
"""

import numpy as np
import torch

from .devices import module_device
from .stepper import Stepper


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
