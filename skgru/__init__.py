"""skgru: scikit-learn estimators for gated recurrent sequence models."""

from ._version import __version__
from .ensemble import SeedEnsembleRegressor
from .persistence import load, save
from .preprocessing import MocapNormalizer
from .regressors import GRUSequenceRegressor, TanhSequenceRegressor

__all__ = [
    "GRUSequenceRegressor",
    "MocapNormalizer",
    "SeedEnsembleRegressor",
    "TanhSequenceRegressor",
    "__version__",
    "load",
    "save",
]
