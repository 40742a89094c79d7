"""How a fitted network's one-step errors carry over from one step to the next.

Sampling draws each generated frame's deviation from the predicted mean. A
network's real errors, in units of its predicted deviation, are often
correlated from one step to the next (its mean lags the motion), and
independent draws then keep the samples' paths too close to the mean.
:func:`lag_one_correlation` measures that correlation on a fit's held-out
steps, for :meth:`sample` to draw with.
"""

import numpy as np


def lag_one_correlation(errors):
    """Each output's correlation between the errors of consecutive steps.

    Parameters
    ----------
    errors : ndarray of shape (n_samples, n_steps, d)
        Errors at each step, NaN where a step has none. Only pairs of
        consecutive steps that both have errors count.

    Returns
    -------
    correlation : ndarray of shape (d,)
        Pearson's correlation over the pairs, in [-1, 1]; 0 for an output
        with fewer than two pairs or whose errors do not vary.
    """
    errors = np.asarray(errors, dtype=np.float64)
    before, after = (
        errors[:, :-1].reshape(-1, errors.shape[-1]),
        errors[:, 1:].reshape(-1, errors.shape[-1]),
    )
    paired = np.isfinite(before) & np.isfinite(after)
    correlation = np.zeros(errors.shape[-1])
    for j in range(errors.shape[-1]):
        a, b = before[paired[:, j], j], after[paired[:, j], j]
        if len(a) < 2:
            continue
        a, b = a - a.mean(), b - b.mean()
        denominator = np.sqrt(np.dot(a, a) * np.dot(b, b))
        if denominator > 0:
            correlation[j] = np.clip(np.dot(a, b) / denominator, -1.0, 1.0)
    return correlation
