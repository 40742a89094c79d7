"""Preprocessing of motion-capture channels for sequence models.

:class:`MocapNormalizer` is the invertible preprocessing of Taylor, Hinton &
Roweis (2006) used on the MIT walking data: optionally make the root
ground-invariant, drop the channels that never change, and z-score the rest.
"""

import copy
import warnings
from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._set_output import _wrap_data_with_container
from sklearn.utils.validation import (
    _check_feature_names_in,
    _get_feature_names,
    check_is_fitted,
)

from ._saved_version import SavedVersionMixin
from ._sequences import (
    adopt_input_attributes,
    check_sequences,
    is_sequence_list,
    named_sequence,
    real_steps_finite,
    validate_on_copy,
)
from ._validation import StrictInterval
from .mocap._root import (
    absolute_to_ground_invariant,
    frames_not_upright,
    ground_invariant_to_absolute,
)

__all__ = ["MocapNormalizer"]


def _finite_result(values, data, method):
    """``values`` in the input's dtype, or a ValueError if they overflowed.

    The input is finite (it was validated), so a non-finite result means the
    values were too large for the arithmetic or for the input's dtype.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        values = values.astype(data.padded.dtype, copy=False)
    if not real_steps_finite(values, data.lengths):
        real = data.real_steps()
        largest = float(np.max(np.abs(data.padded[real]))) if real.any() else 0.0
        raise ValueError(
            f"MocapNormalizer.{method} overflowed: X holds values too large "
            f"(up to {largest:.3g} in magnitude) for the result to be represented "
            f"in {values.dtype}. Scale the data, or pass float64 input."
        )
    return values


def _warn_of_frames_not_upright(data):
    """Warn that frames whose root's z axis does not point up will not come back."""
    counts = [int(frames_not_upright(data.padded[i, :n]).sum()) for i, n in enumerate(data.lengths)]
    total = sum(counts)
    if total:
        first = next(i for i, c in enumerate(counts) if c)
        warnings.warn(
            f"root_transform=True: in {total} of {int(np.sum(data.lengths))} frames (the first "
            f"in sequence {first}) the root's local z axis does not point up; the "
            "ground-invariant form cannot tell such a frame from its mirror image, so "
            "inverse_transform gives it back mirrored. The root transform is for roots "
            "whose local z axis is up (an upright body, z up in the root's frame).",
            UserWarning,
            # Past fit and scikit-learn's wrapper of it, to the caller.
            stacklevel=4,
        )


class _TableOutputFor2DMixin:
    """``transform`` and ``fit_transform`` honouring ``set_output`` for 2D input.

    scikit-learn wraps the output of ``transform`` into a table (pandas,
    polars) whenever ``set_output`` or the global configuration asks for one.
    Sequences (3D arrays, lists of 2D arrays) have no table form, so only 2D
    results are wrapped and sequences are returned as arrays. The methods live
    on this plain class because :class:`~sklearn.base.TransformerMixin` wraps
    automatically only the methods a subclass defines itself.
    """

    def transform(self, X):
        """Drop the constant channels and z-score the others.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features) or \
                (n_sequences, n_timesteps, n_features), or list of 2D arrays
            Frames to transform, in the structure used by :meth:`fit`.

        Returns
        -------
        Xt : ndarray or list of ndarray
            The features in the structure of ``X``: ``(n_samples,
            n_features_out_)``, ``(n_sequences, n_timesteps, n_features_out_)``
            or a list of ``(n_timesteps_i, n_features_out_)``. The dtype of
            ``X`` is kept for float32 and float64 input.
        """
        return self._wrapped(X, self._transform(X, check_new_frames=True))

    def _wrapped(self, X, Xt):
        if isinstance(Xt, np.ndarray) and Xt.ndim == 2:
            return _wrap_data_with_container("transform", Xt, X, self)
        return Xt

    def fit_transform(self, X, y=None):
        """Fit to ``X``, then transform it.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features) or \
                (n_sequences, n_timesteps, n_features), or list of 2D arrays
            Frames to learn from and transform.
        y : None
            Ignored.

        Returns
        -------
        Xt : ndarray or list of ndarray
            The transformed ``X``, as returned by :meth:`transform`.
        """
        # The frames were just fitted: fit has warned of what transform would.
        return self._wrapped(X, self.fit(X, y)._transform(X, check_new_frames=False))


class MocapNormalizer(SavedVersionMixin, _TableOutputFor2DMixin, TransformerMixin, BaseEstimator):
    """Invertible normalisation of motion-capture channels.

    The preprocessing of Taylor, Hinton & Roweis (2006) for the MIT walking
    data: channels that are constant over all frames (bone offsets, locked
    degrees of freedom) are dropped, and the remaining channels are z-scored
    with a mean and standard deviation computed over all frames of all
    sequences. :meth:`inverse_transform` undoes both steps and puts the
    constant channels back with their values.

    Optionally, for data whose root position and heading are absolute (such as
    BVH files), the root is first made ground-invariant (see
    :func:`skgru.mocap.absolute_to_ground_invariant`), so that the features no
    longer depend on where the subject walks or which way they face.

    Parameters
    ----------
    drop_constant : bool, default=True
        Whether to drop the channels that are constant over all frames. When
        False every channel is kept, and a constant channel is centred and
        left unscaled (its scale is 1).
    constant_tol : float, default=1e-10
        A channel is constant when its range ``max - min`` over all frames is
        at most ``constant_tol * max(1, max |x|)``: an absolute tolerance for
        small values and a relative one for large values.
    root_transform : bool, default=False
        Whether columns 0..5 of each sequence hold an absolute root (exponential
        map, then position ``x, y, z`` with z up) to be made ground-invariant
        before anything else. It needs sequences of at least 2 frames (the
        heading change and the floor displacement are differences between
        frames); 2D input is refused. Leave it False for the MIT walking file,
        whose root is already ground-invariant. The inverse gives a frame
        back only while the root's local z axis points up (an upright body);
        :meth:`fit` warns of frames where it does not.
    initial_heading : float, default=0.0
        With ``root_transform=True``, the heading (radians, 0 faces +x,
        counter-clockwise positive) that :meth:`inverse_transform` gives the
        first frame of every sequence.
    initial_position : tuple of 2 floats, default=(0.0, 0.0)
        With ``root_transform=True``, the floor position ``(x, y)`` that
        :meth:`inverse_transform` gives the root in the first frame of every
        sequence.

    Attributes
    ----------
    n_features_in_ : int
        Number of input channels seen during :meth:`fit`.
    feature_names_in_ : ndarray of shape (`n_features_in_`,)
        Names of the input channels, when ``X`` was a 2D table with string
        column names.
    constant_columns_ : ndarray of shape (n_constant,), dtype int64
        Indices of the dropped constant channels (empty when
        ``drop_constant=False``).
    constant_values_ : ndarray of shape (n_constant,)
        Their values: the middle of their range, so a channel that repeats one
        value gets that value back exactly.
    feature_columns_ : ndarray of shape (`n_features_out_`,), dtype int64
        Indices of the kept channels, in the order of the output features.
    mean_ : ndarray of shape (`n_features_out_`,)
        Mean of each kept channel over all frames.
    scale_ : ndarray of shape (`n_features_out_`,)
        Standard deviation of each kept channel over all frames (divided by the
        number of frames, not one less), or 1 for a constant kept channel.
    n_features_out_ : int
        Number of output features.
    n_frames_seen_ : int
        Number of frames the statistics were computed over.

    See Also
    --------
    sklearn.preprocessing.StandardScaler : z-scoring of 2D data.
    skgru.mocap.absolute_to_ground_invariant : The root transform.

    Notes
    -----
    The data follow skgru's convention: a 3D array ``(n_sequences,
    n_timesteps, n_features)``, a list of 2D arrays ``(n_timesteps_i,
    n_features)`` of different lengths, or a 2D array ``(n_samples,
    n_features)`` of independent frames. Every frame counts once in the
    statistics (the padding of a list never does), and results come back in
    the structure they came in. Without the root transform each frame is
    treated on its own, so 2D input of all frames stacked gives the same
    result as the sequences.

    Taylor's MATLAB code divides the standard deviation by ``N - 1``; here it is
    divided by ``N`` as in :class:`~sklearn.preprocessing.StandardScaler` (on
    the MIT file's 3826 frames the two differ by a factor of about 1.00013).

    With ``drop_constant=True``, fitting raises a ``ValueError`` when every
    channel is constant (including a single frame), since no feature would be
    left.

    ``set_output`` applies to 2D input; 3D and list results are always
    returned as arrays, which tables cannot hold.

    The output feature names (:meth:`get_feature_names_out`) are the names of
    the kept input channels; with ``root_transform=True`` columns 0..5 keep
    their names but hold ``[phi, theta, dpsi, u, v, z]``.

    References
    ----------
    G. W. Taylor, G. E. Hinton and S. Roweis, "Modeling Human Motion Using
    Binary Latent Variables", NIPS 2006.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.preprocessing import MocapNormalizer
    >>> rng = np.random.RandomState(0)
    >>> X = rng.normal(size=(2, 50, 4))      # 2 sequences of 50 frames
    >>> X[:, :, 1] = 399.43                  # a bone length: constant
    >>> norm = MocapNormalizer().fit(X)
    >>> norm.feature_columns_
    array([0, 2, 3])
    >>> Z = norm.transform(X)
    >>> Z.shape
    (2, 50, 3)
    >>> bool(np.allclose(Z.reshape(-1, 3).mean(axis=0), 0.0))
    True
    >>> bool(np.allclose(norm.inverse_transform(Z), X))
    True
    """

    _parameter_constraints: dict = {
        "drop_constant": ["boolean"],
        "constant_tol": [StrictInterval(Real, 0, None, closed="left")],
        "root_transform": ["boolean"],
        "initial_heading": [StrictInterval(Real, None, None, closed="neither")],
        "initial_position": ["array-like"],
    }

    def __init__(
        self,
        *,
        drop_constant=True,
        constant_tol=1e-10,
        root_transform=False,
        initial_heading=0.0,
        initial_position=(0.0, 0.0),
    ):
        self.drop_constant = drop_constant
        self.constant_tol = constant_tol
        self.root_transform = root_transform
        self.initial_heading = initial_heading
        self.initial_position = initial_position

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.transformer_tags.preserves_dtype = ["float64", "float32"]
        tags.target_tags.required = False
        return tags

    def _check_root_input(self, data, inverse=False):
        """Refuse input that the root transform cannot be applied to."""
        if not self.root_transform:
            return
        if data.structure == "2d":
            raise ValueError(
                "root_transform=True needs sequences: the heading change and "
                "the floor displacement are differences between consecutive "
                "frames, and a 2D array is read as independent frames "
                "(sequences of length one). Pass one sequence as X[None] (a 3D "
                "array) or [X] (a list)."
            )
        if inverse:
            # fit has checked the channels; the features need no more.
            return
        if data.n_features < 6:
            raise ValueError(
                "root_transform=True needs at least 6 channels (the root's "
                f"rotation and position in columns 0..5); X has {data.n_features}."
            )
        short = np.flatnonzero(data.lengths < 2)
        if short.size:
            raise ValueError(
                "root_transform=True needs sequences of at least 2 frames; "
                f"sequence {int(short[0])} has {int(data.lengths[short[0]])}."
            )

    def _ground_invariant(self, data):
        """Frames in float64, root made ground-invariant when asked."""
        work = data.padded.astype(np.float64, copy=True)
        if self.root_transform:
            for i, n in enumerate(data.lengths):
                work[i, :n] = absolute_to_ground_invariant(work[i, :n])
        return work

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the constant channels and the mean and scale of the others.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features) or \
                (n_sequences, n_timesteps, n_features), or list of 2D arrays
            Frames to learn from: independent frames (2D), equal-length
            sequences (3D) or sequences of different lengths (list).
        y : None
            Ignored.

        Returns
        -------
        self : MocapNormalizer
            The fitted normalizer.
        """
        position = np.asarray(self.initial_position, dtype=np.float64)
        if position.shape != (2,) or not np.all(np.isfinite(position)):
            raise ValueError(
                "initial_position must be two finite numbers (x, y); got "
                f"{self.initial_position!r}."
            )

        # The width and names are recorded on a copy and given to self only
        # once fit succeeds: a failed fit must not leave a half-fitted object.
        data, recorder = validate_on_copy(self, check_sequences, X, reset=True)
        self._check_root_input(data)
        if self.root_transform:
            _warn_of_frames_not_upright(data)
        work = self._ground_invariant(data)
        frames = np.concatenate([work[i, :n] for i, n in enumerate(data.lengths)])

        low, high = frames.min(axis=0), frames.max(axis=0)
        bound = self.constant_tol * np.maximum(1.0, np.maximum(-low, high))
        constant = (high - low) <= bound
        if self.drop_constant:
            if frames.shape[0] < 2:
                raise ValueError(
                    "MocapNormalizer with drop_constant=True needs at least 2 "
                    "frames to tell constant channels from varying ones; got 1 "
                    "sample. Pass drop_constant=False to keep every channel."
                )
            if constant.all():
                raise ValueError(
                    f"Every one of the {frames.shape[1]} channels is constant over "
                    f"the {frames.shape[0]} frames, so no feature is left. Pass "
                    "drop_constant=False to keep them."
                )
            dropped = constant
        else:
            dropped = np.zeros_like(constant)

        kept = frames[:, ~dropped]
        with np.errstate(over="ignore", invalid="ignore"):
            mean, scale = kept.mean(axis=0), kept.std(axis=0)
            middle = (low[dropped] + high[dropped]) / 2.0
        # Checked before any attribute is set: a failed fit leaves nothing behind.
        if not all(np.isfinite(a).all() for a in (mean, scale, middle)):
            raise ValueError(
                "MocapNormalizer.fit overflowed: X holds values too large (up to "
                f"{float(np.max(np.abs(frames))):.3g} in magnitude) for their mean and "
                "standard deviation to be computed in float64. Scale the data first."
            )

        self.constant_columns_ = np.flatnonzero(dropped).astype(np.int64)
        self.feature_columns_ = np.flatnonzero(~dropped).astype(np.int64)
        self.constant_values_ = middle
        self.mean_ = mean
        # A constant channel kept on request is only centred: dividing by a
        # zero (or rounding-level) deviation would blow it up.
        scale[constant[self.feature_columns_]] = 1.0
        self.scale_ = scale
        self.n_features_out_ = int(self.feature_columns_.size)
        self.n_frames_seen_ = int(frames.shape[0])
        adopt_input_attributes(self, recorder)
        return self

    def _check_fitted_state(self):
        """Raise ValueError where fitted attributes do not fit together.

        The safe model format calls this on every normaliser it loads, so
        that a damaged file cannot pick wrong channels or divide by zero.
        """
        if not hasattr(self, "feature_columns_"):
            return
        n_in = getattr(self, "n_features_in_", None)
        kept, dropped = self.feature_columns_, self.constant_columns_
        columns_ok = (
            type(n_in) is int
            and all(
                isinstance(c, np.ndarray) and c.ndim == 1 and c.dtype.kind == "i"
                for c in (kept, dropped)
            )
            and np.array_equal(np.sort(np.concatenate([kept, dropped])), np.arange(n_in))
            and np.all(np.diff(kept) > 0)
        )
        if not columns_ok:
            raise ValueError(
                "its fitted attributes do not fit together: feature_columns_ and "
                f"constant_columns_ are not a split of the {n_in!r} input columns"
            )
        n_out = kept.size
        for name, positive in (("mean_", False), ("scale_", True), ("constant_values_", False)):
            value = getattr(self, name)
            size = dropped.size if name == "constant_values_" else n_out
            ok = (
                isinstance(value, np.ndarray)
                and value.shape == (size,)
                and value.dtype.kind == "f"
                and bool(np.all(np.isfinite(value)))
                and (not positive or bool(np.all(value > 0)))
            )
            if not ok:
                raise ValueError(
                    f"its fitted attributes do not fit together: {name} is not "
                    f"{size} finite values{' above 0' if positive else ''}"
                )
        if getattr(self, "n_features_out_", None) != n_out:
            raise ValueError(
                "its fitted attributes do not fit together: n_features_out_ is not the "
                f"{n_out} feature columns"
            )

    def _transform(self, X, *, check_new_frames):
        check_is_fitted(self)
        data = check_sequences(self, X, reset=False)
        self._check_root_input(data)
        if check_new_frames and self.root_transform:
            _warn_of_frames_not_upright(data)
        work = self._ground_invariant(data)
        if check_new_frames:
            self._warn_of_constants_that_move(work, data)
        Xt = (work[..., self.feature_columns_] - self.mean_) / self.scale_
        return data.restore(_finite_result(Xt, data, "transform"))

    def _warn_of_constants_that_move(self, work, data):
        """Warn where a channel dropped as constant in fit is not constant in ``work``.

        transform drops it and inverse_transform gives back its fitted value,
        so what it does in these frames would be lost without a word.
        """
        if self.constant_columns_.size == 0:
            return
        frames = work[..., self.constant_columns_][data.real_steps()]
        if frames.size == 0:
            return
        departure = np.max(np.abs(frames - self.constant_values_), axis=0)
        bound = self.constant_tol * np.maximum(1.0, np.abs(self.constant_values_))
        moved = self.constant_columns_[departure > bound]
        if moved.size:
            listed = ", ".join(str(c) for c in moved[:10]) + (", ..." if moved.size > 10 else "")
            warnings.warn(
                f"MocapNormalizer: {moved.size} channel(s) that were constant in fit "
                f"vary in these frames (columns {listed}, by up to "
                f"{float(np.max(departure)):.3g}); transform drops them and "
                "inverse_transform gives back their fitted values. Fit on frames where "
                "they move, or pass drop_constant=False.",
                UserWarning,
                stacklevel=4,
            )

    def _check_inverse_input(self, X):
        """Validate features given to inverse_transform.

        They must have the output width, so they are checked against a copy of
        this normalizer whose expected input is the output of ``transform``.
        """
        checker = copy.copy(self)
        checker.n_features_in_ = self.n_features_out_
        # Names are checked only against names seen in fit, as in transform;
        # a list of sequences has those of its (first) DataFrame.
        named = named_sequence(X) if is_sequence_list(X) else X
        if _get_feature_names(named) is not None and hasattr(self, "feature_names_in_"):
            checker.feature_names_in_ = self.get_feature_names_out()
        elif hasattr(checker, "feature_names_in_"):
            del checker.feature_names_in_
        return check_sequences(checker, X, reset=False)

    def inverse_transform(self, X):
        """Map features back to all the input channels.

        Parameters
        ----------
        X : array-like of shape (n_samples, `n_features_out_`) or \
                (n_sequences, n_timesteps, `n_features_out_`), or list of 2D arrays
            Features, as produced by :meth:`transform`.

        Returns
        -------
        X_original : ndarray or list of ndarray
            The channels in the structure of ``X``, with ``n_features_in_``
            columns: the kept channels un-scaled, the constant ones put back
            with their values and, with ``root_transform=True``, the root
            integrated back to absolute coordinates from ``initial_heading``
            and ``initial_position``.
        """
        check_is_fitted(self)
        data = self._check_inverse_input(X)
        self._check_root_input(data, inverse=True)
        n_seq, n_steps = data.padded.shape[:2]
        out = np.empty((n_seq, n_steps, self.n_features_in_), dtype=np.float64)
        out[..., self.feature_columns_] = data.padded * self.scale_ + self.mean_
        out[..., self.constant_columns_] = self.constant_values_
        if self.root_transform:
            for i, n in enumerate(data.lengths):
                out[i, :n] = ground_invariant_to_absolute(
                    out[i, :n],
                    initial_heading=self.initial_heading,
                    initial_position=self.initial_position,
                )
        return data.restore(_finite_result(out, data, "inverse_transform"))

    def get_feature_names_out(self, input_features=None):
        """Names of the output features: those of the kept channels.

        Parameters
        ----------
        input_features : array-like of str or None, default=None
            Input channel names. If None, ``feature_names_in_`` is used when
            defined, otherwise ``["x0", "x1", ..., "x(n_features_in_ - 1)"]``.

        Returns
        -------
        feature_names_out : ndarray of str objects
            The names of the channels in ``feature_columns_``.
        """
        check_is_fitted(self)
        names = _check_feature_names_in(self, input_features)
        return names[self.feature_columns_]
