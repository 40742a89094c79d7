"""Parameter constraints that scikit-learn's ``Interval`` cannot express alone.

They plug into ``_parameter_constraints`` and
:func:`~sklearn.utils._param_validation.validate_params` like any constraint.
"""

from numbers import Real

import numpy as np
from sklearn.utils._param_validation import Interval


class StrictInterval(Interval):
    """An ``Interval`` of numbers that refuses booleans (``True`` is not 1 step)."""

    def is_satisfied_by(self, val):
        return not isinstance(val, (bool, np.bool_)) and super().is_satisfied_by(val)


class FiniteInterval(StrictInterval):
    """A ``StrictInterval`` that also refuses infinite values and NaN."""

    def is_satisfied_by(self, val):
        return super().is_satisfied_by(val) and isinstance(val, Real) and bool(np.isfinite(val))

    def __str__(self):
        return "a finite " + super().__str__().split(" ", 1)[1]
