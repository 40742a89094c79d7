"""What a fit trains on: its samples, the part held out for early stopping, their scale.

:mod:`~skgru._targets` turns each type of target into padded, masked samples;
this module decides which of them a fit learns from and which it validates
on, cuts them into training windows, and computes the statistics that the
network's output is standardised by.
"""

import numpy as np

from . import _auto_parameters as auto_parameters
from . import _targets as targets


def training_and_held_out(
    samples, target_type, rng, *, early_stopping, validation_fraction, window_length, window_stride
):
    """The training samples, the held-out ones, and the held-out ones whole.

    Sequence targets hold out the end of every sequence; one target per
    sequence holds out whole sequences, drawn with ``rng``. "auto" validates
    when at least ``MIN_HELD_OUT`` targets can be held out, else trains on
    them all. The targets are counted before windows are cut, where
    overlapping windows would count a step twice.

    The training and the held-out samples are cut into windows, as early
    stopping scores them; the third part holds the same held-out steps in
    their whole sequences, each predicted from the sequence's start as
    ``predict`` does. Both held-out parts are None without early stopping.
    """
    per_sequence = target_type in targets.ONE_PER_SEQUENCE
    # Each sequence's own length, before its end is held out: its windows
    # are those it would be cut into alone.
    real = samples.mask > 0
    lengths = np.where(real.any(axis=1), real.shape[1] - np.argmax(real[:, ::-1], axis=1), 0)
    train, held_out = samples, None
    if early_stopping is not False:
        train, held_out = _hold_out(samples, per_sequence, validation_fraction, rng)
        n_held, n_train = int(held_out.mask.sum()), int(train.mask.sum())
        if early_stopping == "auto" and not auto_parameters.validates(
            early_stopping, n_held, n_train
        ):
            train, held_out = samples, None
        elif n_held < 1 or n_train < 1:
            raise ValueError(
                f"early_stopping=True with validation_fraction={validation_fraction} "
                f"leaves no training or no validation target out of {n_train + n_held} "
                "(the last steps of each sequence are held out; with one target per "
                "sequence, whole sequences): use more data, another "
                "validation_fraction or early_stopping=False."
            )
    if per_sequence:
        return train, held_out, held_out
    whole = held_out
    if held_out is not None:
        held_out = targets.cut_windows(held_out, window_length, window_stride, lengths)
    return targets.cut_windows(train, window_length, window_stride, lengths), held_out, whole


def _hold_out(samples, per_sequence, validation_fraction, rng):
    """Split ``samples`` into training and held-out parts (see :func:`training_and_held_out`)."""
    if not per_sequence:
        return targets.hold_out_tails(samples, validation_fraction)
    n_val = int(round(validation_fraction * len(samples)))
    order = rng.permutation(len(samples))
    return samples.take(np.sort(order[n_val:])), samples.take(np.sort(order[:n_val]))


def input_mean(samples):
    """The inputs' mean over the real steps of ``samples``: where ``mean_reversion`` draws a frame.

    Over the training windows, as the targets' standardisation, so a step
    that two overlapping windows hold counts twice.
    """
    return samples.inputs[samples.mask.astype(bool)].mean(axis=0)


def target_standardisation(samples, residual, mean_reversion=0.0, input_offset=None):
    """The targets' mean and standard deviation, which the network's output maps to.

    With ``residual`` these are the statistics of the change from the input
    (from the input drawn ``mean_reversion`` of the way toward
    ``input_offset``).
    """
    real = samples.mask.astype(bool)
    values = samples.targets[real]
    if residual:
        inputs = samples.inputs[real]
        if mean_reversion:
            inputs = inputs - mean_reversion * (inputs - input_offset)
        values = values - inputs
    with np.errstate(over="ignore", invalid="ignore"):
        offset = values.mean(axis=0)
        scale = values.std(axis=0)
    if not (np.isfinite(offset).all() and np.isfinite(scale).all()):
        raise ValueError(
            "The targets are too large to be standardised in float64 (values up "
            f"to {float(np.max(np.abs(values))):.3g} in magnitude; with y=None the "
            "targets are X's next steps); scale them first."
        )
    # Constant targets (or a single one) keep unit scale.
    scale[scale < 10 * np.finfo(np.float64).eps * np.maximum(1.0, np.abs(offset))] = 1.0
    return offset, scale
