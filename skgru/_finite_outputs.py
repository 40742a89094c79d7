"""Refusing non-finite network outputs, which come from inputs far outside the training scale.

Input is validated finite before it reaches a network, so an output that is
NaN or infinite means the values overflowed inside it; the error says so
rather than handing the caller NaN.
"""

import numpy as np

from ._sequences import real_steps_finite


def _refuse_non_finite(what):
    raise ValueError(
        f"The {what} are not finite: X holds values too large for the network "
        "(scale the inputs as the training data were)."
    )


def check_finite_outputs(values, what):
    """Return ``values``, or refuse them when any is not finite (``what`` names them)."""
    if not np.isfinite(values).all():
        _refuse_non_finite(what)
    return values


def check_finite_steps(values, lengths, what):
    """:func:`check_finite_outputs` on the real steps of padded ``values`` (n, max_length, k)."""
    if not real_steps_finite(values, lengths):
        _refuse_non_finite(what)
    return values
