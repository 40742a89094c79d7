"""How a fitted network's one-step errors carry over from one step to the next.

Sampling draws each generated frame's deviation from the predicted mean. A
network's real errors, in units of its predicted deviation, are often
correlated from one step to the next (its mean lags the motion), and
independent draws then keep the samples' paths too close to the mean.
:func:`lag_one_correlation` measures that correlation on a fit's held-out
steps, for :meth:`sample` to draw with.
"""

import numpy as np


def lag_one_correlation(blocks):
    """Each output's correlation between the errors of consecutive steps.

    Parameters
    ----------
    blocks : iterable of ndarray of shape (n_samples, n_steps, d)
        Errors at each step of some samples, NaN where a step has none.
        Only pairs of consecutive steps of one sample that both have errors
        count; the blocks are summed up one by one, so they need not be
        held at once.

    Returns
    -------
    correlation : ndarray of shape (d,)
        Pearson's correlation over the pairs, in [-1, 1]; 0 for an output
        with fewer than two pairs or whose errors do not vary.
    """
    sums = None
    for errors in blocks:
        errors = np.asarray(errors, dtype=np.float64)
        before, after = errors[:, :-1], errors[:, 1:]
        paired = np.isfinite(before) & np.isfinite(after)
        a, b = np.where(paired, before, 0.0), np.where(paired, after, 0.0)
        block = [paired.sum(axis=(0, 1)), a, b, a * a, b * b, a * b]
        block = block[:1] + [v.sum(axis=(0, 1)) for v in block[1:]]
        sums = block if sums is None else [s + v for s, v in zip(sums, block)]
    if sums is None:
        return np.zeros(0)
    count, sum_a, sum_b, sum_aa, sum_bb, sum_ab = sums
    correlation = np.zeros(len(count))
    enough = count >= 2
    n = np.where(enough, count, 1)
    covariance = sum_ab - sum_a * sum_b / n
    variance_a = sum_aa - sum_a**2 / n
    variance_b = sum_bb - sum_b**2 / n
    denominator = np.sqrt(np.clip(variance_a, 0, None) * np.clip(variance_b, 0, None))
    varies = enough & (denominator > 1e-12 * np.maximum(sum_aa + sum_bb, 1e-300))
    correlation[varies] = covariance[varies] / denominator[varies]
    return np.clip(correlation, -1.0, 1.0)
