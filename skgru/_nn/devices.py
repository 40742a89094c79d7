"""Devices, dtypes, threads and random generators for the torch side.

Everything the estimators need to know about where a network lives and in
which precision it computes, without handling torch objects themselves.
"""

import copy
import os
from contextlib import contextmanager

import torch

TORCH_DTYPES = {"float32": torch.float32, "float64": torch.float64}


@contextmanager
def torch_threads(n_threads):
    """Run the block with ``n_threads`` intra-op torch threads, then restore.

    ``None`` leaves torch's setting alone; ``-1`` means one per CPU core,
    and no count goes above that.
    """
    if n_threads is None:
        yield
        return
    previous = torch.get_num_threads()
    cores = os.cpu_count() or 1
    # More threads than cores only compete for them, and an absurd count (a
    # hostile model file's, say) kills the process inside the thread pool.
    wanted = cores if n_threads == -1 else min(int(n_threads), cores)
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
        raise ValueError(f"Unsupported device {device!r}; use 'cpu', 'cuda', 'cuda:N' or 'auto'.")
    if resolved.type == "cuda" and resolved.index is not None:
        if resolved.index >= torch.cuda.device_count():
            raise ValueError(
                f"device={device!r} was asked for, but only "
                f"{torch.cuda.device_count()} CUDA device(s) are available."
            )
    return resolved


def same_device(a, b):
    """Whether torch devices ``a`` and ``b`` are one device ("cuda" is the current one)."""

    def index(device):
        if device.type == "cuda" and device.index is None:
            return torch.cuda.current_device()
        return device.index

    return a.type == b.type and (a.type == "cpu" or index(a) == index(b))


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


def copy_module(module):
    """A deep copy of ``module`` that cuDNN can run as it runs the original.

    A deep copy gives each recurrent layer's weights memory of their own;
    on CUDA cuDNN then warns at every call and gathers them again, so the
    copy's weights are put back into one block (a no-op on the CPU).
    """
    duplicate = copy.deepcopy(module)
    for layer in duplicate.modules():
        if isinstance(layer, torch.nn.RNNBase):
            layer.flatten_parameters()
    return duplicate


def to_cpu_copy(module):
    """A copy of ``module`` with every tensor on the CPU; the original stays put."""
    return copy.deepcopy(module).cpu()


def to_cpu_state(value):
    """A copy of ``value`` (an optimiser's state dict) with every tensor on the CPU.

    ``Optimizer.load_state_dict`` moves the tensors back to its parameters'
    device, so the moments survive a pickle without CUDA at load time.
    """
    if torch.is_tensor(value):
        return value.detach().cpu().clone()
    if isinstance(value, dict):
        return {key: to_cpu_state(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(to_cpu_state(item) for item in value)
    return value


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
