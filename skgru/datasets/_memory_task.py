"""The paper's memory task: remember two inputs seen some steps ago."""

from numbers import Integral, Real

import numpy as np
from sklearn.utils import check_random_state


def make_memory_task(n_sequences=100, n_timesteps=20, *, lags=(3, 5), noise=0.0, random_state=None):
    """Generate the memory task of Pezeshki (2015), section 4.1.

    Each sequence has two uniform inputs on [-1, 1]; the target at step t is
    ``x[t - lags[0], 0] + x[t - lags[1], 1]`` (0 where a lag reaches before the
    start). The paper uses 100 sequences of 20 steps and lags (3, 5).

    Parameters
    ----------
    n_sequences : int, default=100
        Number of sequences.
    n_timesteps : int, default=20
        Steps per sequence; must exceed the longest lag.
    lags : tuple of two int, default=(3, 5)
        How many steps back the first and the second input are read.
    noise : float, default=0.0
        Standard deviation of Gaussian noise added to the targets.
    random_state : int, RandomState instance or None, default=None
        Seeds the draw.

    Returns
    -------
    X : ndarray of shape (n_sequences, n_timesteps, 2)
        The inputs.
    y : ndarray of shape (n_sequences, n_timesteps, 1)
        The targets, one per step.

    Examples
    --------
    >>> from skgru.datasets import make_memory_task
    >>> X, y = make_memory_task(random_state=0)
    >>> X.shape, y.shape
    ((100, 20, 2), (100, 20, 1))
    >>> bool(y[0, 7, 0] == X[0, 4, 0] + X[0, 2, 1])
    True
    """
    for name, value in (("n_sequences", n_sequences), ("n_timesteps", n_timesteps)):
        if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}.")
    try:
        lags = tuple(lags)
    except TypeError:
        raise ValueError(f"lags must be two non-negative integers, got {lags!r}.") from None
    if len(lags) != 2 or not all(
        isinstance(k, Integral) and not isinstance(k, bool) and k >= 0 for k in lags
    ):
        raise ValueError(f"lags must be two non-negative integers, got {lags!r}.")
    if max(lags) >= n_timesteps:
        raise ValueError(f"n_timesteps={n_timesteps} must exceed the longest lag ({max(lags)}).")
    if not (isinstance(noise, Real) and not isinstance(noise, bool) and 0 <= noise < np.inf):
        raise ValueError(f"noise must be a finite number >= 0, got {noise!r}.")
    rng = check_random_state(random_state)
    X = rng.uniform(-1.0, 1.0, size=(n_sequences, n_timesteps, 2))
    y = np.zeros((n_sequences, n_timesteps, 1))
    for feature, lag in enumerate(lags):
        y[:, lag:, 0] += X[:, : n_timesteps - lag, feature]
    if noise:
        y += noise * rng.normal(size=y.shape)
    return X, y
