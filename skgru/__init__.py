"""skgru: scikit-learn estimators for gated recurrent sequence models."""

from ._version import __version__
from .regressors import GRUSequenceRegressor, TanhSequenceRegressor

__all__ = ["GRUSequenceRegressor", "TanhSequenceRegressor", "__version__"]
