"""Parameter constraints that scikit-learn's ``Interval`` cannot express alone,
and the validation of a method's arguments in the name of the estimator's class.

The constraints plug into ``_parameter_constraints`` and
:func:`~sklearn.utils._param_validation.validate_params` like any constraint.
"""

import functools
import inspect
from numbers import Real

import numpy as np
from sklearn import config_context, get_config
from sklearn.utils._param_validation import Interval, validate_parameter_constraints


def validate_method_params(constraints):
    """Like ``validate_params`` for a method, naming the caller's own class.

    scikit-learn's decorator names the class that defines the method, so a
    base class's method would speak of a class that users never make.
    Nested validation is skipped, as ``prefer_skip_nested_validation=True``
    does.
    """

    def decorator(method):
        signature = inspect.signature(method)

        @functools.wraps(method)
        def wrapper(self, *args, **kwargs):
            skip = get_config()["skip_parameter_validation"]
            if not skip:
                bound = signature.bind(self, *args, **kwargs)
                bound.apply_defaults()
                params = {k: v for k, v in bound.arguments.items() if k in constraints}
                validate_parameter_constraints(
                    constraints, params, caller_name=f"{type(self).__name__}.{method.__name__}"
                )
            with config_context(skip_parameter_validation=True):
                return method(self, *args, **kwargs)

        return wrapper

    return decorator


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
