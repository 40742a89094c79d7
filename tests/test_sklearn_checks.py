"""scikit-learn's estimator checks, every one of them, on the default parameters."""

import pytest
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from skgru import GRUSequenceRegressor, SeedEnsembleRegressor, TanhSequenceRegressor

pytestmark = pytest.mark.slow

ESTIMATORS = [
    GRUSequenceRegressor(),
    GRUSequenceRegressor(reset_after=False),
    TanhSequenceRegressor(),
    GRUSequenceRegressor(loss="gaussian"),
    TanhSequenceRegressor(loss="gaussian"),
    SeedEnsembleRegressor(n_estimators=2),
]


@parametrize_with_checks(ESTIMATORS)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: repr(e))
def test_param_validation(estimator):
    check_param_validation(type(estimator).__name__, estimator)
