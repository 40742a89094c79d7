"""The scores of the sequence regressors: R^2 and Gaussian (mixture) log-densities.

Each works on rows of targets and predictions, the real steps of the
sequences already taken out of their padding.
"""

import numpy as np
from scipy.special import logsumexp
from sklearn.metrics import r2_score
from sklearn.utils.validation import check_array

_HALF_LOG_TWO_PI = 0.5 * np.log(2.0 * np.pi)


def score_r2(y_true, y_pred):
    """R^2 as a float, refusing fewer than two targets, where it is undefined.

    scikit-learn returns NaN there with a warning; a search would then rank
    the candidate silently, so the cause is raised instead.
    """
    y_true = check_array(y_true, ensure_2d=False, dtype=np.float64, input_name="y")
    y_pred = np.asarray(y_pred, dtype=np.float64)
    if len(y_pred) < 2:
        raise ValueError(
            f"R^2 needs at least 2 target values to score, got {len(y_pred)}: "
            "score more sequences, or longer ones."
        )
    if y_true.shape == y_pred.shape:
        # R^2 is unchanged when an output and its prediction are scaled alike;
        # scaling each output by its largest magnitude keeps the sums of
        # squares from overflowing for huge values (or vanishing for tiny ones).
        # A power of two scales exactly, so ordinary scores stay bit for bit.
        largest = np.atleast_1d(
            np.maximum(np.max(np.abs(y_true), axis=0), np.max(np.abs(y_pred), axis=0))
        )
        scale = np.ldexp(1.0, np.frexp(largest)[1])
        scale[~(np.isfinite(largest) & (largest > 0))] = 1.0
        y_true, y_pred = y_true / scale, y_pred / scale
    with np.errstate(over="ignore", divide="ignore"):
        score = float(r2_score(y_true, y_pred))
    if not np.isfinite(score):
        raise ValueError(
            "R^2 cannot be represented: the targets vary far too little compared "
            "with the errors of the predictions (their ratio overflows float64)."
        )
    return score


def held_out_score(pred, true):
    """The early-stopping score of held-out rows: R^2 pooled over the outputs.

    Each output's squared errors are summed (``multioutput="variance_weighted"``),
    so an output that barely moves on the held-out steps cannot swamp the
    others. A single row has no R^2; its negated squared error ranks the
    epochs alike.
    """
    if true.shape[0] < 2:
        return -float(np.mean((pred - true) ** 2))
    return float(r2_score(true, pred, multioutput="variance_weighted"))


def gaussian_log_density(true, mean, std):
    """Each row's Gaussian log-density, summed over the last axis (outputs).

    Refuses a standard deviation of 0 (training residuals of a perfect fit).
    """
    if not (std > 0).all():
        raise ValueError(
            "The Gaussian log-likelihood needs standard deviations above 0, but the "
            "training residuals of some output are exactly 0 (a perfect fit): "
            "refit with loss='gaussian', which learns a standard deviation."
        )
    z = (true - mean) / std
    return (-0.5 * z**2 - np.log(std) - _HALF_LOG_TWO_PI).sum(axis=-1)


def gaussian_mixture_log_density(true, log_weights, means, stds):
    """Each row's log-density under a mixture of diagonal Gaussians.

    ``true`` is (m, d); ``log_weights`` (m, K), the log of each component's
    weight; ``means`` and ``stds`` (m, K, d). A row's density is over its
    last axis (the outputs), as in :func:`gaussian_log_density`.
    """
    per_component = gaussian_log_density(true[:, None], means, stds)
    return logsumexp(log_weights + per_component, axis=1)
