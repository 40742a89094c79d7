"""The skgru version that a pickled or saved estimator was made by.

An estimator's state carries the version that saved it; loading it under
another version warns (:class:`~skgru.exceptions.VersionMismatchWarning`), as
scikit-learn warns of its own versions.
"""

import warnings

from ._version import __version__
from .exceptions import VersionMismatchWarning

_KEY = "_skgru_version"


def stamped(state):
    """``state`` (a dict of ``__getstate__``) with this skgru's version in it."""
    return {**state, _KEY: __version__}


def check_saved_version(estimator, state):
    """Remove the saved version from ``state``, warning if it is not this skgru's."""
    saved = state.pop(_KEY, None)
    if saved is not None and saved != __version__:
        warnings.warn(
            f"This {type(estimator).__name__} was saved by skgru {saved} and is loaded "
            f"by skgru {__version__}; it may not behave the same.",
            VersionMismatchWarning,
        )


class SavedVersionMixin:
    """Pickled state that records the skgru version, and warns when another one loads it.

    Put it before ``BaseEstimator`` among the bases; a class that edits its
    state calls ``super()`` for the stamped state and, once its edits to a
    loaded state are done, to restore it.
    """

    def __getstate__(self):
        return stamped(super().__getstate__())

    def __setstate__(self, state):
        state = dict(state)
        check_saved_version(self, state)
        super().__setstate__(state)
