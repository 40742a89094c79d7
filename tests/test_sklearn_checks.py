"""scikit-learn's estimator checks: every one on each estimator class, the numeric ones on variants.

Each class runs every check on its default parameters. A variant of a class
(another cell, another loss on the tanh RNN) shares the class's validation,
parameters and fitted-attribute code, so it runs the checks whose outcome
depends on what its network computes: fitting, predicting, refitting,
pickling, subsets and orders of samples, one sample or one feature.
"""

import functools

import pytest
from sklearn.utils.estimator_checks import (
    check_dataframe_column_names_consistency,
    check_param_validation,
    estimator_checks_generator,
    parametrize_with_checks,
)

from skgru import GRUSequenceRegressor, SeedEnsembleRegressor, TanhSequenceRegressor

pytestmark = pytest.mark.slow

ESTIMATORS = [
    GRUSequenceRegressor(),
    TanhSequenceRegressor(),
    GRUSequenceRegressor(loss="gaussian"),
    # The ensemble's own code is the wrapper: short member fits are enough
    # to check it, and its members are the class checked above.
    SeedEnsembleRegressor(GRUSequenceRegressor(max_iter=15), n_estimators=2),
]

VARIANTS = [
    GRUSequenceRegressor(reset_after=False),
    TanhSequenceRegressor(loss="gaussian"),
    GRUSequenceRegressor(loss="gaussian_mixture"),
]

NUMERIC_CHECKS = {
    "check_regressors_train",
    "check_fit_idempotent",
    "check_methods_subset_invariance",
    "check_methods_sample_order_invariance",
    "check_estimators_pickle",
    "check_regressor_multioutput",
    "check_supervised_y_2d",
    "check_fit2d_1sample",
    "check_fit2d_1feature",
    "check_pipeline_consistency",
    "check_dict_unchanged",
    "check_fit_check_is_fitted",
}


def _check_name(check):
    return (check.func if isinstance(check, functools.partial) else check).__name__


def _numeric_checks():
    for estimator in VARIANTS:
        for est, check in estimator_checks_generator(estimator, legacy=True, mark=None):
            if _check_name(check) in NUMERIC_CHECKS:
                yield pytest.param(est, check, id=f"{estimator!r}-{_check_name(check)}")


# The ensemble's short member fits stop at max_iter by design.
@pytest.mark.filterwarnings("ignore:GRUSequenceRegressor reached max_iter=15")
@parametrize_with_checks(ESTIMATORS)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


@pytest.mark.parametrize(("estimator", "check"), list(_numeric_checks()))
def test_variant_numeric_checks(estimator, check):
    check(estimator)


def test_every_numeric_check_runs_on_each_variant():
    # A check renamed or dropped by scikit-learn must not silently leave the
    # variants unchecked.
    for estimator in VARIANTS:
        names = {
            _check_name(check)
            for _, check in estimator_checks_generator(estimator, legacy=True, mark=None)
        }
        assert NUMERIC_CHECKS <= names, NUMERIC_CHECKS - names


@pytest.mark.parametrize("estimator", ESTIMATORS + VARIANTS, ids=lambda e: repr(e))
def test_param_validation(estimator):
    check_param_validation(type(estimator).__name__, estimator)


# Not among the checks that parametrize_with_checks runs: scikit-learn runs it
# on its own estimators only. A fit on a DataFrame with y must not warn that
# X has no feature names.
@pytest.mark.filterwarnings("ignore:GRUSequenceRegressor reached max_iter=15")
@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: repr(e))
def test_dataframe_column_names_consistency(estimator):
    pytest.importorskip("pandas")
    check_dataframe_column_names_consistency(type(estimator).__name__, estimator)
