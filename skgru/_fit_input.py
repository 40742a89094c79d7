"""What ``fit`` of a recurrent regressor accepts: X, the type of its targets, the options.

:func:`validate_fit_input` reads the type of target from the structure of
``y`` (see :mod:`~skgru._targets`) and validates both arrays;
:func:`check_training_options` refuses the options that cannot apply to
those targets, before any training starts.
"""

from numbers import Integral

import numpy as np
from sklearn.utils.validation import check_array, validate_data

from . import _targets as targets
from ._sequences import (
    check_dimensions,
    check_sequences,
    is_sequence_input,
    positive_strides,
    rows_as_sequences,
)


def validate_fit_input(estimator, X, y):
    """Return (sequences, type of target, targets as needed by build_samples)."""
    name = type(estimator).__name__
    if y is None:
        if not is_sequence_input(X):
            # Validate first so that 1D, sparse or empty X get sklearn's errors.
            check_sequences(estimator, X)
            raise ValueError(
                f"{name}.fit(X) with y=None trains next-step prediction, which "
                "needs sequences: X must be 3D (n_sequences, n_timesteps, "
                "n_features) or a list of 2D arrays. A 2D X means (n_samples, "
                "n_features), i.e. sequences of length one. Pass a single "
                "recording of shape (n_timesteps, n_features) as X[None] or [X]."
            )
        return check_sequences(estimator, X, min_length=2), targets.NEXT_STEP, None
    if is_sequence_input(y):
        if not is_sequence_input(X):
            raise ValueError(
                "Per-step targets (3D y or a list of 2D arrays) need sequence "
                "input: X must be 3D or a list of 2D arrays, not 2D."
            )
        seqs = check_sequences(estimator, X)
        return seqs, targets.PER_STEP, targets.check_step_targets(y, seqs, name)
    if is_sequence_input(X):
        seqs = check_sequences(estimator, X)
        y = check_array(y, ensure_2d=False, dtype=np.float64, input_name="y", ensure_min_samples=1)
        if y.ndim > 2:
            raise ValueError(f"y must be 1D, 2D or 3D; got shape {y.shape}.")
        if y.shape[0] != seqs.n_sequences:
            raise ValueError(
                f"X has {seqs.n_sequences} sequences but y has {y.shape[0]} rows; they must match."
            )
    else:
        # The other branches check X's dimensions in check_sequences.
        check_dimensions(X, name)
        X, y = validate_data(
            estimator, X, y, multi_output=True, y_numeric=True, dtype=(np.float64, np.float32)
        )
        # Already validated with y: checked once more, a DataFrame's names
        # would be compared with the array validate_data made of it.
        seqs = rows_as_sequences(X)
    target_type = targets.LAST_1D if y.ndim == 1 else targets.LAST_2D
    y = y.reshape(y.shape[0], -1).astype(np.float64, copy=False)
    return seqs, target_type, positive_strides(y)


def check_training_options(estimator, seqs, target_type, n_outputs):
    """Refuse options that cannot apply to these targets."""
    if estimator.residual != "auto" and estimator.residual and n_outputs != seqs.n_features:
        raise ValueError(
            "residual=True predicts the change from the current input, so the "
            f"targets must have as many outputs as X has features ({seqs.n_features}); "
            f"y has {n_outputs}."
        )
    if (
        isinstance(estimator.window_stride, Integral)
        and estimator.window_length is not None
        and estimator.window_stride > estimator.window_length
    ):
        raise ValueError(
            f"window_stride={estimator.window_stride} is longer than window_length="
            f"{estimator.window_length}: the steps between two windows would never be "
            "trained on. Use a stride of at most the window's length, or 'auto'."
        )
    if estimator.rollout_steps not in (0, "auto") and target_type != targets.NEXT_STEP:
        raise ValueError(
            f"rollout_steps={estimator.rollout_steps} feeds the model's outputs back as "
            "its next inputs, which only next-step training (fit(X) with y=None) "
            "allows; use rollout_steps=0 with targets y."
        )
    if estimator.rollout_noise_scale and estimator.loss in ("huber", "squared_error"):
        raise ValueError(
            f"rollout_noise_scale={estimator.rollout_noise_scale} draws the frames that "
            "the rollouts feed back from the network's predicted distribution, which "
            f"loss={estimator.loss!r} does not have; use loss='gaussian' or "
            "'gaussian_mixture', or rollout_noise_scale=0."
        )
