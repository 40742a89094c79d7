"""Validation of sequence data, shared by every skgru estimator.

The convention, everywhere in skgru: the first axis indexes independent
sequences and the last axis is always the features.

* a 3D array ``(n_sequences, n_timesteps, n_features)``;
* a list of 2D arrays ``(n_timesteps_i, n_features)`` of different lengths;
* a 2D array keeps scikit-learn's meaning ``(n_samples, n_features)``:
  ``n_samples`` sequences of length one.

:func:`check_sequences` turns any of these into a :class:`Sequences` record (a
padded 3D array plus the true lengths) and remembers the structure, so that a
result can be handed back in the structure the caller used.
"""

from dataclasses import dataclass

import numpy as np
from sklearn.utils.validation import check_array, validate_data

FLOAT_DTYPES = (np.float64, np.float32)


@dataclass
class Sequences:
    """Padded sequences with their true lengths.

    Attributes
    ----------
    padded : ndarray of shape (n_sequences, max_length, n_features)
        The sequences, zero-padded after their last real step.
    lengths : ndarray of shape (n_sequences,), dtype int64
        The number of real steps of each sequence.
    kind : {"2d", "3d", "list"}
        The structure the data came in.
    """

    padded: np.ndarray
    lengths: np.ndarray
    kind: str

    @property
    def n_sequences(self):
        return self.padded.shape[0]

    @property
    def n_features(self):
        return self.padded.shape[2]

    @property
    def ragged(self):
        return self.kind == "list"

    def unpad(self):
        """Return the sequences as a list of 2D arrays of their true length."""
        return [self.padded[i, :n] for i, n in enumerate(self.lengths)]

    def restore(self, values):
        """Give ``values`` (n_sequences, max_length, k) back in this structure.

        2D input gives ``(n_sequences, k)``, 3D input ``(n_sequences,
        n_timesteps, k)`` and list input a list of ``(n_timesteps_i, k)``.
        """
        if self.kind == "2d":
            return values[:, 0, :]
        if self.kind == "3d":
            return values
        return [values[i, :n] for i, n in enumerate(self.lengths)]


def is_sequence_list(X):
    """Whether ``X`` is a list (or tuple) of 2D arrays, i.e. ragged sequences.

    A list of 1D rows (such as ``X.tolist()`` of a 2D array) is not: it keeps
    scikit-learn's meaning of a 2D array.
    """
    if not isinstance(X, (list, tuple)) or len(X) == 0:
        return False
    return all(ndim(x) == 2 for x in X)


def ndim(X):
    """Number of dimensions of array-like ``X`` without converting it.

    Objects that are neither arrays nor lists count as 0, which sends them down
    scikit-learn's own validation.
    """
    if hasattr(X, "ndim") and isinstance(getattr(X, "ndim"), int):
        return X.ndim
    if hasattr(X, "shape"):
        return len(X.shape)
    if isinstance(X, (list, tuple)):
        return 1 + ndim(X[0]) if len(X) else 1
    return 0


def _check_width(estimator, n_features, reset):
    if reset:
        estimator.n_features_in_ = n_features
        # 3D and list input carry no column names.
        if hasattr(estimator, "feature_names_in_"):
            del estimator.feature_names_in_
        return
    expected = getattr(estimator, "n_features_in_", None)
    if expected is not None and n_features != expected:
        raise ValueError(
            f"X has {n_features} features, but {type(estimator).__name__} is "
            f"expecting {expected} features as input."
        )


def _pad(arrays, dtype):
    lengths = np.array([a.shape[0] for a in arrays], dtype=np.int64)
    n_features = arrays[0].shape[1]
    padded = np.zeros((len(arrays), int(lengths.max()), n_features), dtype=dtype)
    for i, a in enumerate(arrays):
        padded[i, : a.shape[0]] = a
    return padded, lengths


def check_sequences(
    estimator,
    X,
    *,
    reset=True,
    dtype=FLOAT_DTYPES,
    ensure_all_finite=True,
    min_length=1,
    copy=False,
):
    """Validate sequence input ``X`` and record ``n_features_in_``.

    Parameters
    ----------
    estimator : BaseEstimator
        The estimator that receives ``X``; ``n_features_in_`` is set on it when
        ``reset`` is True and checked against it otherwise.
    X : array-like of shape (n_samples, n_features) or \
            (n_sequences, n_timesteps, n_features), or list of 2D arrays
        The input, in skgru's data convention.
    reset : bool, default=True
        Whether to record the number of features (in ``fit``) or to check it.
    dtype : dtype or tuple of dtypes, default=(float64, float32)
        Passed to :func:`~sklearn.utils.check_array`.
    ensure_all_finite : bool, default=True
        Whether NaN and infinite values raise.
    min_length : int, default=1
        The fewest time steps a sequence may have.
    copy : bool, default=False
        Whether to force a copy of 2D and 3D input.

    Returns
    -------
    Sequences
    """
    name = type(estimator).__name__
    if is_sequence_list(X):
        arrays = [
            check_array(
                x,
                dtype=dtype,
                ensure_all_finite=ensure_all_finite,
                ensure_min_samples=0,
                input_name=f"X[{i}]",
            )
            for i, x in enumerate(X)
        ]
        widths = {a.shape[1] for a in arrays}
        if len(widths) > 1:
            raise ValueError(
                "All sequences in a list must have the same number of features "
                f"(the size of their last axis); got {sorted(widths)} in {name}."
            )
        # Mixed float32/float64 sequences: keep the widest.
        common = np.result_type(*[a.dtype for a in arrays])
        data = Sequences(*_pad(arrays, common), kind="list")
        _check_width(estimator, data.n_features, reset)
    elif ndim(X) == 3 and not hasattr(X, "iloc"):
        X = check_array(
            X,
            dtype=dtype,
            allow_nd=True,
            ensure_all_finite=ensure_all_finite,
            ensure_min_features=1,
            copy=copy,
            input_name="X",
        )
        if X.shape[2] == 0:
            raise ValueError(
                f"Found array with 0 feature(s) (shape={X.shape}) while a minimum "
                f"of 1 is required by {name}."
            )
        lengths = np.full(X.shape[0], X.shape[1], dtype=np.int64)
        data = Sequences(X, lengths, kind="3d")
        _check_width(estimator, data.n_features, reset)
    else:
        X = validate_data(
            estimator,
            X,
            reset=reset,
            dtype=dtype,
            ensure_all_finite=ensure_all_finite,
            copy=copy,
        )
        data = Sequences(
            X[:, None, :], np.ones(X.shape[0], dtype=np.int64), kind="2d"
        )
    too_short = np.flatnonzero(data.lengths < min_length)
    if too_short.size:
        raise ValueError(
            f"{name} needs sequences of at least {min_length} time step(s); "
            f"sequence {int(too_short[0])} has {int(data.lengths[too_short[0]])}."
        )
    return data
