"""skgru: scikit-learn estimators for gated recurrent sequence models.

The estimators load on first use, so that the subpackages without torch
(:mod:`skgru.mocap`) can be imported without it.
"""

import importlib

from ._version import __version__

# Public name -> the module that defines it.
_PUBLIC = {
    "GRUSequenceRegressor": "regressors",
    "MocapNormalizer": "preprocessing",
    "SeedEnsembleRegressor": "ensemble",
    "TanhSequenceRegressor": "regressors",
    "load": "persistence",
    "save": "persistence",
}

__all__ = [
    "GRUSequenceRegressor",
    "MocapNormalizer",
    "SeedEnsembleRegressor",
    "TanhSequenceRegressor",
    "__version__",
    "load",
    "save",
]


def __getattr__(name):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted({*globals(), *_PUBLIC})
