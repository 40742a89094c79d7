"""skgru: scikit-learn estimators for gated recurrent sequence models."""

from ._version import __version__

__all__ = ["__version__"]
