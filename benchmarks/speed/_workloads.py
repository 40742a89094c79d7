"""The benchmark workloads and their sizes, full and quick.

* W1, the paper's memory task: 100 sequences x 20 steps x 2 features, 7
  hidden units, batch 20, one target per step.
* W2, motion-sized next-step training: 3,800 frames x 49 features cut into
  windows of 100, 120 hidden units, batch 8. The frames are synthetic
  (smooth sinusoids plus noise, z-scored): the time of a step does not depend
  on the values, and the benchmark needs no data file.
* W3, generation: seed 50 frames, then generate 1,000 (120 hidden units, 49
  features), at batch 1 and 64.

skgru runs every fit configured like the hand loop (:func:`skgru_regressor`).
"""

import warnings
from dataclasses import dataclass, field

import numpy as np

from skgru.datasets import make_memory_task


@dataclass(frozen=True)
class Sizes:
    """How big each benchmark is; ``FULL`` for the record, ``QUICK`` for the smoke test."""

    repeats: int
    w1_sequences: int
    w1_epochs: int
    w2_frames: int
    w2_epochs: int
    w3_steps: int
    w3_batches: tuple
    long_frames: int
    long_epochs: int
    threads_predict_sequences: int
    threads_w1_epochs: int
    threads_w2_epochs: int
    grid_epochs: int
    grid_cv: int
    grid_backend: str
    memory_runs: tuple = field(default=())
    memory_in_process: bool = False
    hidden_w2: int = 120
    gemm_size: int = 1024


FULL = Sizes(
    repeats=7,
    w1_sequences=100,
    w1_epochs=30,
    w2_frames=3800,
    w2_epochs=10,
    w3_steps=1000,
    w3_batches=(1, 64),
    long_frames=3800,
    long_epochs=1,
    threads_predict_sequences=10,
    # Shorter fits here: two threads on a busy machine can be many times slower.
    threads_w1_epochs=10,
    threads_w2_epochs=3,
    grid_epochs=15,
    grid_cv=3,
    grid_backend="loky",
    memory_runs=(
        ("predict", 1, 10000),
        ("predict", 10, 10000),
        ("predict", 100, 10000),
        ("predict", 100, 1000),
        ("sample", 1, 10000),
        ("sample", 10, 10000),
        ("sample", 100, 10000),
        ("sample", 100, 1000),
    ),
)

QUICK = Sizes(
    repeats=1,
    w1_sequences=20,
    w1_epochs=1,
    w2_frames=300,
    w2_epochs=1,
    w3_steps=20,
    w3_batches=(1, 4),
    long_frames=300,
    long_epochs=1,
    threads_predict_sequences=2,
    threads_w1_epochs=1,
    threads_w2_epochs=1,
    grid_epochs=1,
    grid_cv=2,
    # Threads instead of worker processes: quick checks the code, and starting
    # processes that import torch would take most of its time.
    grid_backend="threading",
    memory_runs=(("predict", 2, 300), ("sample", 2, 300)),
    memory_in_process=True,
    hidden_w2=16,
    gemm_size=256,
)


def memory_task(n_sequences=100):
    """W1: inputs (n_sequences, 20, 2) and per-step targets (n_sequences, 20, 1)."""
    return make_memory_task(n_sequences=n_sequences, n_timesteps=20, random_state=0)


def motion_like(n_frames, n_features=49, seed=0):
    """One smooth, z-scored recording of shape (n_frames, n_features)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)[:, None]
    period = rng.uniform(20.0, 60.0, size=n_features)
    phase = rng.uniform(0.0, 2 * np.pi, size=n_features)
    frames = np.sin(2 * np.pi * t / period + phase) + 0.1 * rng.standard_normal(
        (n_frames, n_features)
    )
    return (frames - frames.mean(axis=0)) / frames.std(axis=0)


def next_step_windows(recording, window_length):
    """Inputs and next-step targets cut into zero-padded windows, as skgru cuts them.

    Returns arrays of shape (n_windows, window_length, n_features); the hand
    loops train on exactly these.
    """
    inputs, targets = recording[:-1], recording[1:]
    n_windows = -(-len(inputs) // window_length)
    pad = n_windows * window_length - len(inputs)

    def cut(a):
        a = np.pad(a, [(0, pad), (0, 0)])
        return a.reshape(n_windows, window_length, a.shape[-1])

    return cut(inputs), cut(targets)


def skgru_regressor(cls, hidden_size, batch_size, epochs, **params):
    """A regressor that runs exactly ``epochs`` epochs, configured like the hand loop.

    The same work as the hand loop: the plain mean squared error of each
    step's output at a constant learning rate over windows that do not
    overlap, and nothing the defaults add for sequences (no held-out windows,
    rollouts, residual output, input differences, weight decay or gradient
    clipping); one thread.
    """
    like_the_loop = dict(
        hidden_size=hidden_size,
        batch_size=batch_size,
        max_iter=epochs,
        n_iter_no_change=epochs,
        tol=0.0,
        max_grad_norm=None,
        learning_rate_init=0.01,
        learning_rate="constant",
        alpha=0.0,
        early_stopping=False,
        residual=False,
        input_differences=False,
        rollout_steps=0,
        # The hand loop's windows do not overlap ("auto" would cut twice as many).
        window_stride=None,
        # Its loss is the mean squared error of every step.
        loss="squared_error",
        burn_in=0,
        random_state=0,
    )
    return cls(**dict(like_the_loop, **params))


def quiet(run):
    """``run`` with its warnings silenced."""

    def call():
        with warnings.catch_warnings():
            # Fixed epoch counts never converge by the estimator's criterion.
            warnings.simplefilter("ignore")
            return run()

    return call
