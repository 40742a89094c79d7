"""The shared base of skgru's recurrent regressors."""

import copy
import warnings
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import r2_score
from sklearn.utils import check_random_state
from sklearn.utils._available_if import available_if
from sklearn.utils._param_validation import Interval, Options, StrOptions, validate_params
from sklearn.utils.validation import check_array, check_is_fitted, validate_data

from . import _auto_parameters as auto_parameters
from . import _targets as targets
from ._monitor import LearningRateSchedule, StoppingMonitor, TrainingHistory
from ._nn import devices, inference, training
from ._nn.network import build_network
from ._progress import EpochProgress
from ._sequences import (
    adopt_input_attributes,
    check_sequences,
    is_sequence_input,
    ndim,
    real_steps_finite,
    validate_on_copy,
)
from ._validation import FiniteInterval, StrictInterval
from ._version import __version__

_HALF_LOG_TWO_PI = 0.5 * np.log(2.0 * np.pi)

# What sample() accepts, shared with the ensembles of these regressors.
SAMPLE_PARAMETERS = {
    "X": ["array-like"],
    "n_steps": [StrictInterval(Integral, 1, None, closed="left")],
    "noise_scale": [FiniteInterval(Real, 0, None, closed="left")],
    "random_state": ["random_state"],
}


def gaussian_log_density(true, mean, std):
    """Each row's Gaussian log-density, summed over the last axis (outputs).

    Refuses a standard deviation of 0 (training residuals of a perfect fit).
    """
    if not (std > 0).all():
        raise ValueError(
            "The Gaussian log-likelihood needs standard deviations above 0, but the "
            "training residuals of some output are exactly 0 (a perfect fit): "
            "refit with loss='gaussian', which learns a standard deviation."
        )
    z = (true - mean) / std
    return (-0.5 * z**2 - np.log(std) - _HALF_LOG_TWO_PI).sum(axis=-1)


def _refuse_non_finite(what):
    raise ValueError(
        f"The {what} are not finite: X holds values too large for the network "
        "(scale the inputs as the training data were)."
    )


def check_finite_outputs(values, what):
    """Refuse non-finite outputs: they come from inputs far outside the training scale."""
    if not np.isfinite(values).all():
        _refuse_non_finite(what)
    return values


def check_finite_steps(values, lengths, what):
    """:func:`check_finite_outputs` on the real steps of padded ``values`` (n, max_length, k)."""
    if not real_steps_finite(values, lengths):
        _refuse_non_finite(what)
    return values


_PER_STEP_MODEL = (
    "This model predicts one output per step; y must be 3D or a list of 2D arrays "
    "matching X, or None for next-step scoring."
)

# Sequences longer than this are run in chunks at inference when no
# window_length is set, to bound torch's memory.
_DEFAULT_CHUNK = 1000


def _seeds_from(random_state, n_seeds):
    """``n_seeds`` int seeds (int64 array) drawn from ``random_state``, leaving global RNGs alone.

    None draws fresh entropy rather than from numpy's global generator.
    """
    if random_state is None:
        return (np.random.SeedSequence().generate_state(n_seeds) >> 1).astype(np.int64)
    rng = check_random_state(random_state)
    return rng.randint(np.iinfo(np.int32).max, size=n_seeds).astype(np.int64)


def _seed_from(random_state):
    """One int seed drawn from ``random_state`` (see :func:`_seeds_from`)."""
    return int(_seeds_from(random_state, 1)[0])


def _r2_score(y_true, y_pred):
    """R^2 as a float, refusing fewer than two targets, where it is undefined.

    scikit-learn returns NaN there with a warning; a search would then rank
    the candidate silently, so the cause is raised instead.
    """
    y_true = check_array(y_true, ensure_2d=False, dtype=np.float64, input_name="y")
    y_pred = np.asarray(y_pred, dtype=np.float64)
    if len(y_pred) < 2:
        raise ValueError(
            f"R^2 needs at least 2 target values to score, got {len(y_pred)}: "
            "score more sequences, or longer ones."
        )
    if y_true.shape == y_pred.shape:
        # R^2 is unchanged when an output and its prediction are scaled alike;
        # scaling each output by its largest magnitude keeps the sums of
        # squares from overflowing for huge values (or vanishing for tiny ones).
        # A power of two scales exactly, so ordinary scores stay bit for bit.
        largest = np.atleast_1d(np.maximum(np.max(np.abs(y_true), axis=0),
                                           np.max(np.abs(y_pred), axis=0)))
        scale = np.ldexp(1.0, np.frexp(largest)[1])
        scale[~(np.isfinite(largest) & (largest > 0))] = 1.0
        y_true, y_pred = y_true / scale, y_pred / scale
    with np.errstate(over="ignore", divide="ignore"):
        score = float(r2_score(y_true, y_pred))
    if not np.isfinite(score):
        raise ValueError(
            "R^2 cannot be represented: the targets vary far too little compared "
            "with the errors of the predictions (their ratio overflows float64)."
        )
    return score


def _target_standardisation(samples, residual):
    """The targets' mean and standard deviation, which the network's output maps to.

    With ``residual`` these are the statistics of the change from the input.
    """
    real = samples.mask.astype(bool)
    values = samples.targets[real]
    if residual:
        values = values - samples.inputs[real]
    with np.errstate(over="ignore", invalid="ignore"):
        offset = values.mean(axis=0)
        scale = values.std(axis=0)
    if not (np.isfinite(offset).all() and np.isfinite(scale).all()):
        raise ValueError(
            "The targets are too large to be standardised in float64 (values up "
            f"to {float(np.max(np.abs(values))):.3g} in magnitude; with y=None the "
            "targets are X's next steps); scale them first."
        )
    # Constant targets (or a single one) keep unit scale.
    scale[scale < 10 * np.finfo(np.float64).eps * np.maximum(1.0, np.abs(offset))] = 1.0
    return offset, scale


@dataclass
class _TrainingStart:
    """Where a fit starts: a new network, or the fitted one with its optimiser state.

    ``previous_weights`` (warm start only) are restored if the fit diverges.
    """

    module: object
    optimizer_state: object
    previous_weights: object
    history: TrainingHistory


class VersionMismatchWarning(UserWarning):
    """A model pickled by another version of skgru was loaded."""


class BaseSequenceRegressor(RegressorMixin, BaseEstimator):
    """Base class of the recurrent regressors; subclasses choose the cell.

    Not to be used directly: see :class:`~skgru.GRUSequenceRegressor` and
    :class:`~skgru.TanhSequenceRegressor`.
    """

    _cell = None

    # Parameters added after the first release, with the value that trains
    # as skgru did before each existed: a model saved without one (a pickle,
    # or a safe file) loads with that value, so a refit or a warm start goes
    # on as the model was trained rather than with a newer default.
    _parameters_added = {"rollout_weight": 1.0, "ema_momentum": 0.0}

    _parameter_constraints = {
        "hidden_size": [Interval(Integral, 1, None, closed="left")],
        "num_layers": [Interval(Integral, 1, None, closed="left")],
        "learning_rate_init": [Interval(Real, 0, None, closed="neither"),
                               StrOptions({"auto"})],
        "learning_rate": [StrOptions({"constant", "cosine", "adaptive"})],
        "solver": [StrOptions({"adam", "sgd"})],
        "momentum": [Interval(Real, 0, 1, closed="both")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "batch_size": [StrOptions({"auto"}), Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "n_iter_no_change": [Interval(Integral, 1, None, closed="left")],
        "early_stopping": ["boolean", StrOptions({"auto"})],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
        "max_grad_norm": [Interval(Real, 0, None, closed="neither"), None],
        "alpha": [Interval(Real, 0, None, closed="left")],
        "ema_momentum": [Interval(Real, 0, 1, closed="left")],
        "window_length": [Interval(Integral, 1, None, closed="left"), None],
        "window_stride": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"}), None],
        "residual": ["boolean", StrOptions({"auto"})],
        "input_differences": ["boolean", StrOptions({"auto"})],
        "input_noise": [Interval(Real, 0, None, closed="left")],
        "rollout_steps": [Interval(Integral, 0, None, closed="left"), StrOptions({"auto"})],
        "rollout_weight": [Interval(Real, 0, None, closed="left")],
        "loss": [StrOptions({"squared_error", "gaussian"})],
        "dtype": [StrOptions({"float32", "float64"})],
        "device": [str],
        "n_threads": [
            Interval(Integral, 1, None, closed="left"),
            Options(Integral, {-1}),
            None,
        ],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
        "warm_start": ["boolean"],
    }

    def __init__(
        self,
        hidden_size=64,
        *,
        num_layers=1,
        learning_rate_init="auto",
        learning_rate="cosine",
        solver="adam",
        momentum=0.9,
        max_iter=200,
        batch_size="auto",
        tol=1e-4,
        n_iter_no_change=10,
        early_stopping="auto",
        validation_fraction=0.1,
        max_grad_norm=1.0,
        alpha=1e-4,
        ema_momentum=0.995,
        window_length=100,
        window_stride="auto",
        residual="auto",
        input_differences="auto",
        input_noise=0.0,
        rollout_steps="auto",
        rollout_weight=1.0,
        loss="squared_error",
        dtype="float32",
        device="cpu",
        n_threads=1,
        random_state=None,
        verbose=False,
        warm_start=False,
    ):
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.learning_rate_init = learning_rate_init
        self.learning_rate = learning_rate
        self.solver = solver
        self.momentum = momentum
        self.max_iter = max_iter
        self.batch_size = batch_size
        self.tol = tol
        self.n_iter_no_change = n_iter_no_change
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.max_grad_norm = max_grad_norm
        self.alpha = alpha
        self.ema_momentum = ema_momentum
        self.window_length = window_length
        self.window_stride = window_stride
        self.residual = residual
        self.input_differences = input_differences
        self.input_noise = input_noise
        self.rollout_steps = rollout_steps
        self.rollout_weight = rollout_weight
        self.loss = loss
        self.dtype = dtype
        self.device = device
        self.n_threads = n_threads
        self.random_state = random_state
        self.verbose = verbose
        self.warm_start = warm_start

    # ------------------------------------------------------------------ tags

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.target_tags.required = False
        tags.target_tags.multi_output = True
        return tags

    # ------------------------------------------------------------ validation

    def _cell_options(self):
        """Keyword arguments of the network that only some cells have."""
        return {}

    def _validate_fit_input(self, X, y):
        """Return (sequences, type of target, targets as needed by build_samples)."""
        name = type(self).__name__
        if y is None:
            if not is_sequence_input(X):
                # Validate first so that 1D, sparse or empty X get sklearn's errors.
                check_sequences(self, X)
                raise ValueError(
                    f"{name}.fit(X) with y=None trains next-step prediction, which "
                    "needs sequences: X must be 3D (n_sequences, n_timesteps, "
                    "n_features) or a list of 2D arrays. A 2D X means (n_samples, "
                    "n_features), i.e. sequences of length one. Pass a single "
                    "recording of shape (n_timesteps, n_features) as X[None] or [X]."
                )
            return check_sequences(self, X, min_length=2), targets.NEXT_STEP, None
        if is_sequence_input(y):
            if not is_sequence_input(X):
                raise ValueError(
                    "Per-step targets (3D y or a list of 2D arrays) need sequence "
                    "input: X must be 3D or a list of 2D arrays, not 2D."
                )
            seqs = check_sequences(self, X)
            return seqs, targets.PER_STEP, targets.check_step_targets(y, seqs, name)
        if is_sequence_input(X):
            seqs = check_sequences(self, X)
            y = check_array(
                y, ensure_2d=False, dtype=np.float64, input_name="y", ensure_min_samples=1
            )
            if y.ndim > 2:
                raise ValueError(f"y must be 1D, 2D or 3D; got shape {y.shape}.")
            if y.shape[0] != seqs.n_sequences:
                raise ValueError(
                    f"X has {seqs.n_sequences} sequences but y has {y.shape[0]} "
                    "rows; they must match."
                )
        else:
            X, y = validate_data(
                self, X, y, multi_output=True, y_numeric=True, dtype=(np.float64, np.float32)
            )
            seqs = check_sequences(self, X, reset=False)
        target_type = targets.LAST_1D if y.ndim == 1 else targets.LAST_2D
        return seqs, target_type, y.reshape(y.shape[0], -1).astype(np.float64, copy=False)

    def _check_training_options(self, seqs, target_type, n_outputs):
        """Refuse options that cannot apply to these targets."""
        if self.residual != "auto" and self.residual and n_outputs != seqs.n_features:
            raise ValueError(
                "residual=True predicts the change from the current input, so the "
                f"targets must have as many outputs as X has features ({seqs.n_features}); "
                f"y has {n_outputs}."
            )
        if (isinstance(self.window_stride, Integral) and self.window_length is not None
                and self.window_stride > self.window_length):
            raise ValueError(
                f"window_stride={self.window_stride} is longer than window_length="
                f"{self.window_length}: the steps between two windows would never be "
                "trained on. Use a stride of at most the window's length, or 'auto'."
            )
        if self.rollout_steps not in (0, "auto") and target_type != targets.NEXT_STEP:
            raise ValueError(
                f"rollout_steps={self.rollout_steps} feeds the model's outputs back as "
                "its next inputs, which only next-step training (fit(X) with y=None) "
                "allows; use rollout_steps=0 with targets y."
            )

    # ------------------------------------------------------------------- fit

    def _random_seed(self):
        return _seed_from(self.random_state)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Fit the network to sequences.

        Parameters
        ----------
        X : array-like of shape (n_sequences, n_timesteps, n_features), list of \
                2D arrays, or array-like of shape (n_samples, n_features)
            Input sequences; the last axis is always the features. A 2D X is
            ``n_samples`` sequences of length one.
        y : None or array-like, default=None
            ``None`` trains next-step prediction (``x[:-1]`` -> ``x[1:]``);
            1D or 2D, one target per sequence from its last step; 3D or a list
            of 2D arrays matching X's lengths, one target per step.

        Returns
        -------
        self : object
            The fitted estimator.
        """
        (seqs, target_type, y_values), recorder = validate_on_copy(
            self, type(self)._validate_fit_input, X, y
        )
        with devices.torch_threads(self.n_threads):
            self._fit(seqs, target_type, y_values)
        adopt_input_attributes(self, recorder)
        return self

    def __sklearn_is_fitted__(self):
        return hasattr(self, "module_")

    def _fit(self, seqs, target_type, y_values):
        """Train on validated input, then store every fitted attribute at once.

        Nothing is stored before the end, so that an error or an interrupt
        outside the epochs leaves a previous fit whole; an interrupt during the
        epochs keeps the model trained so far.
        """
        n_outputs = y_values.shape[-1] if y_values is not None else seqs.n_features
        self._check_training_options(seqs, target_type, n_outputs)
        seed = self._random_seed()
        rng, generator = np.random.default_rng(seed), devices.make_generator(seed)
        resolved = auto_parameters.resolve(self, target_type)
        samples, held_out = self._training_samples(seqs, target_type, y_values, rng,
                                                   resolved.window_stride)
        resolved = resolved.with_samples(
            early_stopping=held_out is not None,
            batch_size=auto_parameters.training_batch_size(self.batch_size, len(samples)),
        )
        start = self._start_training(seqs, samples, target_type, n_outputs, generator,
                                     resolved)
        trainer = self._make_trainer(start, samples, generator, resolved)
        validation = (None if held_out is None else training.RealSteps(
            start.module, held_out.inputs, held_out.targets, held_out.mask))
        monitor = StoppingMonitor(tol=self.tol, n_iter_no_change=self.n_iter_no_change,
                                  early_stopping=validation is not None)
        first_epoch = start.history.n_iter
        self._run_epochs(trainer, start, monitor, rng, validation, resolved)
        if monitor.best_weights is not None:
            start.module.load_state_dict(monitor.best_weights)
        best_epoch = (first_epoch + monitor.best_epoch if validation is not None
                      else start.history.n_iter)
        if validation is not None and monitor.best_epoch == 0:
            self._warn_kept_start(first_epoch > 0, start.history.n_iter - first_epoch,
                                  target_type, resolved.residual)
        start.module.eval()
        # A forward pass only: the inference batch, larger, is faster.
        residual_std = self._residual_std(trainer, np.arange(len(samples)),
                                          self._inference_batch())

        self.module_ = start.module
        self._optimizer_state = trainer.optimizer.state_dict()
        self._optimizer_solver = self.solver
        self._target_type = target_type
        self.n_outputs_ = n_outputs
        self.n_iter_ = start.history.n_iter
        self.loss_curve_ = start.history.loss_curve
        validating = validation is not None
        self.validation_scores_ = start.history.validation_scores if validating else None
        self.best_validation_score_ = monitor.best_score if validating else None
        self.best_loss_ = (float(np.min(self.loss_curve_))
                           if not validating and self.loss_curve_ else None)
        self.residual_std_ = residual_std
        self.best_epoch_ = best_epoch
        for name, value in resolved.fitted_attributes().items():
            setattr(self, name, value)

    def _warn_kept_start(self, continued, n_epochs, target_type, residual):
        whole = target_type in targets.ONE_PER_SEQUENCE
        held_out = (f"sequences (validation_fraction={self.validation_fraction} of them)"
                    if whole else f"steps (the last validation_fraction="
                    f"{self.validation_fraction} of each sequence)")
        if continued:
            start, consequence = "the fitted weights it continued from", ""
        else:
            start = "its starting weights"
            consequence = ", so the model predicts as if untrained" + (
                " (no change from the current input)" if residual else "")
        warnings.warn(
            f"{type(self).__name__} kept {start}: in {n_epochs} epoch(s) of training, "
            f"no epoch scored better on the held-out {held_out} than they "
            f"did{consequence}. The training data may hold too little to learn from, "
            "or the held-out part differs from the rest: try more data, a larger "
            "n_iter_no_change, another validation_fraction or early_stopping=False.",
            ConvergenceWarning,
        )

    def _start_training(self, seqs, samples, target_type, n_outputs, generator, resolved):
        """The network, optimiser state and history a fit starts from: new or continued."""
        if not (self.warm_start and hasattr(self, "module_")):
            module = self._build_module(seqs.n_features, n_outputs, samples, generator,
                                        resolved)
            module = module.to(device=devices.resolve_device(self.device),
                               dtype=devices.TORCH_DTYPES[self.dtype])
            return _TrainingStart(module, None, None, TrainingHistory())
        if self._is_gaussian() != (self.loss == "gaussian"):
            raise ValueError(
                f"warm_start=True continues the previous fit, so loss={self.loss!r} "
                "cannot change the network's output; the model was fitted with loss="
                f"{'gaussian' if self._is_gaussian() else 'squared_error'!r}. Refit "
                "with warm_start=False."
            )
        if target_type != self._target_type or n_outputs != self.n_outputs_:
            raise ValueError(
                "warm_start=True continues the previous fit, so the targets must "
                f"have the same type and width; got {target_type} with {n_outputs} "
                f"output(s), the model has {self._target_type} with "
                f"{self.n_outputs_}."
            )
        # Moments of another optimiser do not carry over to this one. A copy:
        # the optimiser updates its state in place, and a fit that diverges
        # must leave the fitted model's state as it was.
        same_solver = getattr(self, "_optimizer_solver", "adam") == self.solver
        optimizer_state = copy.deepcopy(self._optimizer_state) if same_solver else None
        history = TrainingHistory(list(self.loss_curve_),
                                  list(getattr(self, "validation_scores_", None) or []),
                                  self.n_iter_)
        return _TrainingStart(self.module_, optimizer_state, devices.snapshot(self.module_),
                              history)

    def _make_trainer(self, start, samples, generator, resolved):
        optimizer = training.make_optimizer(
            start.module, solver=self.solver, learning_rate=resolved.learning_rate_init,
            momentum=self.momentum, alpha=self.alpha, state=start.optimizer_state,
        )
        return training.Trainer(
            start.module, samples.inputs, samples.targets, samples.mask,
            optimizer=optimizer, generator=generator, max_grad_norm=self.max_grad_norm,
            input_noise=self.input_noise, rollout_steps=resolved.rollout_steps,
            rollout_weight=self.rollout_weight, ema_momentum=self.ema_momentum,
        )

    def _run_epochs(self, trainer, start, monitor, rng, validation, resolved):
        """Train epoch after epoch until the monitor stops it or max_iter is reached."""
        history = start.history
        n_train = len(trainer.real_steps)
        batch_size = resolved.batch_size
        learning_rate = resolved.learning_rate_init
        schedule = LearningRateSchedule(self.learning_rate, learning_rate, self.max_iter)
        if validation is not None:
            # The starting weights are the first candidate: a fit that never
            # improves on them on held-out steps keeps them.
            monitor.start(self._validation_score(validation, batch_size),
                          devices.snapshot(trainer.module))
        try:
            progress = EpochProgress(self.max_iter, self.verbose, type(self).__name__)
            for epoch in progress:
                trainer.set_learning_rate(schedule.rate(epoch))
                loss = trainer.train_epoch(rng.permutation(n_train), batch_size)
                score = (self._validation_score(validation, batch_size)
                         if validation is not None else None)
                history.record(loss, score)
                progress.report(loss, score)
                stalled = monitor.update(loss, score, lambda: devices.snapshot(trainer.module))
                if stalled and not schedule.reduce_on_plateau():
                    break
                if stalled:
                    monitor.restart()
        except training.DivergenceError:
            if start.previous_weights is not None:
                start.module.load_state_dict(start.previous_weights)
            raise ValueError(self._divergence_message(
                history.n_iter, learning_rate,
                kept=start.previous_weights is not None)) from None
        except KeyboardInterrupt:
            warnings.warn(
                f"Training interrupted after {history.n_iter} complete epoch(s); the "
                "model trained so far is kept.",
                UserWarning,
            )
            history.n_iter = max(history.n_iter, 1)
        else:
            if not monitor.converged:
                warnings.warn(
                    f"{type(self).__name__} reached max_iter={self.max_iter} without "
                    "converging (no n_iter_no_change epochs without improvement).",
                    ConvergenceWarning,
                )

    def _divergence_message(self, n_iter, learning_rate, *, kept):
        """Why training diverged, and what to change."""
        clip = (
            ", and gradients are not clipped (max_grad_norm=None)"
            if self.max_grad_norm is None
            else f", or max_grad_norm={self.max_grad_norm} is too loose"
        )
        return (
            f"Training diverged: the loss became NaN or infinite after {n_iter} "
            f"epoch(s). The learning rate (learning_rate_init={learning_rate}) "
            f"is likely too high{clip}; inputs of very large magnitude can also cause "
            "this (scale them)." + (" The previous fitted state was kept." if kept else "")
        )

    def _build_module(self, n_features, n_outputs, samples, generator, resolved):
        residual = resolved.residual
        module = build_network(
            generator,
            self._cell,
            n_features,
            self.hidden_size,
            n_outputs,
            num_layers=self.num_layers,
            residual=residual,
            gaussian=self.loss == "gaussian",
            input_differences=resolved.input_differences,
            **self._cell_options(),
        )
        offset, scale = _target_standardisation(samples, residual)
        module.output_offset.copy_(devices.as_tensor_like(offset, module.output_offset))
        module.output_scale.copy_(devices.as_tensor_like(scale, module.output_scale))
        return module

    def _training_samples(self, seqs, target_type, y_values, rng, window_stride):
        """The training samples, and the held-out ones (None without early stopping).

        Sequence targets hold out the end of every sequence; one target per
        sequence holds out whole sequences. "auto" validates when at least
        ``MIN_HELD_OUT`` targets can be held out, else trains on them all.
        The targets are counted before windows are cut, where overlapping
        windows would count a step twice.
        """
        samples = targets.build_samples(target_type, seqs, y_values)
        per_sequence = target_type in targets.ONE_PER_SEQUENCE
        train, held_out = samples, None
        if self.early_stopping is not False:
            train, held_out = self._hold_out(samples, per_sequence, rng)
            n_held, n_train = int(held_out.mask.sum()), int(train.mask.sum())
            if self.early_stopping == "auto" and not auto_parameters.validates(
                    "auto", n_held, n_train):
                train, held_out = samples, None
            elif n_held < 1 or n_train < 1:
                raise ValueError(
                    f"early_stopping=True with validation_fraction={self.validation_fraction} "
                    f"leaves no training or no validation target out of {n_train + n_held} "
                    "(the last steps of each sequence are held out; with one target per "
                    "sequence, whole sequences): use more data, another "
                    "validation_fraction or early_stopping=False."
                )
        if per_sequence:
            return train, held_out
        if held_out is not None:
            held_out = targets.cut_windows(held_out, self.window_length, window_stride)
        return targets.cut_windows(train, self.window_length, window_stride), held_out

    def _hold_out(self, samples, per_sequence, rng):
        """Split ``samples`` into training and held-out parts (see :meth:`_training_samples`)."""
        if not per_sequence:
            return targets.hold_out_tails(samples, self.validation_fraction)
        n_val = int(round(self.validation_fraction * len(samples)))
        order = rng.permutation(len(samples))
        return samples.take(np.sort(order[n_val:])), samples.take(np.sort(order[:n_val]))

    def _validation_score(self, validation, batch_size):
        pred, true = validation.predict_change(np.arange(len(validation)), batch_size)
        if true.shape[0] < 2:
            return -float(np.mean((pred - true) ** 2))
        return float(r2_score(true, pred, multioutput="variance_weighted"))

    def _residual_std(self, trainer, train_idx, batch_size):
        pred, true = trainer.predict_real_steps(train_idx, batch_size)
        return (true - pred).std(axis=0)

    # --------------------------------------------------------------- predict

    def _chunk_length(self):
        return self.window_length or _DEFAULT_CHUNK

    def _inference_batch(self):
        return 256 if self.batch_size == "auto" else max(self.batch_size, 64)

    def _is_gaussian(self):
        return self.module_.gaussian

    def _forward(self, seqs, with_std=False):
        """Outputs at every step (n, max_length, n_outputs), and with ``with_std`` their stds.

        A model trained with the squared error has one standard deviation per
        output, that of its training residuals.
        """
        gaussian = with_std and self._is_gaussian()
        with devices.torch_threads(self.n_threads):
            out = inference.forward_chunked(
                devices.as_float64(self.module_),
                seqs.padded,
                batch_size=self._inference_batch(),
                chunk_length=self._chunk_length(),
                with_std=gaussian,
            )
        if not with_std:
            return check_finite_steps(out, seqs.lengths, "predictions")
        # A writable array, not a broadcast view: it is handed to the caller.
        mean, std = out if gaussian else (out, np.tile(self.residual_std_, out.shape[:-1] + (1,)))
        check_finite_steps(mean, seqs.lengths, "predictions")
        check_finite_steps(std, seqs.lengths, "predicted standard deviations")
        return mean, std

    def _in_target_structure(self, seqs, values):
        """Per-step ``values`` in the structure that ``y`` had in :meth:`fit`."""
        if self._target_type in targets.ONE_PER_SEQUENCE:
            last = values[np.arange(seqs.n_sequences), seqs.lengths - 1]
            return last.ravel() if self._target_type == targets.LAST_1D else last
        return seqs.restore(values)

    def predict(self, X, return_std=False):
        """Predict with the fitted network, in float64.

        Parameters
        ----------
        X : array-like of shape (n_sequences, n_timesteps, n_features), list of \
                2D arrays, or array-like of shape (n_samples, n_features)
            Input sequences, as in :meth:`fit`.
        return_std : bool, default=False
            Also return the standard deviation of each prediction: the one the
            network outputs with ``loss="gaussian"``, and the training
            residuals' (:attr:`residual_std_`) with ``loss="squared_error"``.

        Returns
        -------
        y_pred : ndarray or list of ndarray
            In the structure that ``y`` had in :meth:`fit`: (n_sequences,) or
            (n_sequences, n_outputs) for one target per sequence; one output
            per step, (n_sequences, n_timesteps, n_outputs) or a list, for
            per-step targets and for next-step training (``y=None``), where
            step t holds the prediction of step t + 1. A 2D X gives
            (n_samples, n_outputs).
        y_std : ndarray or list of ndarray
            The standard deviations, in the structure of ``y_pred``. Only
            returned when ``return_std`` is True.
        """
        check_is_fitted(self)
        seqs = check_sequences(self, X, reset=False)
        if not return_std:
            return self._in_target_structure(seqs, self._forward(seqs))
        mean, std = self._forward(seqs, with_std=True)
        return self._in_target_structure(seqs, mean), self._in_target_structure(seqs, std)

    def _check_next_step_scoring(self, seqs, method):
        if self.n_outputs_ != self.n_features_in_:
            raise ValueError(
                f"{method}(X) with y=None scores next-step prediction, which needs a "
                "model whose outputs have X's width; pass y."
            )
        if int(seqs.lengths.min()) < 2:
            raise ValueError(
                f"{method}(X) with y=None needs sequences of at least 2 steps (the "
                "output at step t is scored against X at step t + 1)."
            )

    def _paired_rows(self, seqs, y, method, with_std=False):
        """Targets and outputs (and stds) at every scored step, and the sequence of each.

        Returns a tuple ``(true, pred[, std], owner)`` of row arrays.
        """
        n = seqs.n_sequences
        if y is None:
            self._check_next_step_scoring(seqs, method)
            true = np.concatenate([s[1:] for s in seqs.unpad()], axis=0)
            target_type, counts = targets.NEXT_STEP, seqs.lengths - 1
        elif is_sequence_input(y):
            true_padded = targets.check_step_targets(y, seqs, type(self).__name__)
            true = targets.flatten_real_steps(true_padded, seqs, targets.PER_STEP)
            target_type, counts = targets.PER_STEP, seqs.lengths
        else:
            raise ValueError(_PER_STEP_MODEL)
        outputs = self._forward(seqs, with_std)
        outputs = outputs if with_std else (outputs,)
        rows = [targets.flatten_real_steps(o, seqs, target_type) for o in outputs]
        return (true, *rows, np.repeat(np.arange(n), counts))

    def score(self, X, y=None):
        """Return the coefficient of determination R^2 of the predictions.

        Parameters
        ----------
        X : array-like or list of 2D arrays
            Input sequences, as in :meth:`fit`.
        y : None or array-like, default=None
            True targets in the structure used in :meth:`fit`. ``None`` scores
            next-step prediction: the output at step t against X at t + 1.
            So GridSearchCV's default scoring works with ``y=None``.

        Returns
        -------
        score : float
            R^2 over all real steps, averaged over outputs (as
            :func:`~sklearn.metrics.r2_score` with ``multioutput="uniform_average"``).
        """
        check_is_fitted(self)
        seqs = check_sequences(self, X, reset=False)
        if y is None or is_sequence_input(y):
            true, pred, _ = self._paired_rows(seqs, y, "score")
            return _r2_score(true, pred)
        pred = self.predict(X)
        if isinstance(pred, list) or ndim(pred) == 3:
            raise ValueError(_PER_STEP_MODEL)
        return _r2_score(y, pred)

    def _check_score_samples(self):
        if getattr(self, "_target_type", None) in targets.ONE_PER_SEQUENCE:
            raise AttributeError(
                "score_samples is offered for models of sequences (next-step training "
                "or one target per step); with one target per sequence, the "
                "log-density of each target follows from predict(X, return_std=True)."
            )
        return True

    @available_if(_check_score_samples)
    def score_samples(self, X, y=None):
        """Log-likelihood of each sequence under the model's Gaussian, in nats.

        The density of each target is that of a Gaussian with the predicted
        mean and standard deviation (see ``predict(X, return_std=True)``),
        independent across outputs and steps given the past; a sequence's
        log-likelihood is the sum over its scored steps and outputs. Divide by
        the number of scored steps for a figure per frame. Offered for models
        of sequences: next-step training (``y=None``) and one target per step.

        Parameters
        ----------
        X : array-like or list of 2D arrays
            Input sequences, as in :meth:`fit`.
        y : None or array-like, default=None
            True targets in the structure used in :meth:`fit`. ``None`` scores
            next-step prediction: each step's prediction against X's next step.

        Returns
        -------
        log_likelihood : ndarray of shape (n_sequences,)
        """
        check_is_fitted(self)
        seqs = check_sequences(self, X, reset=False)
        true, mean, std, owner = self._paired_rows(seqs, y, "score_samples", with_std=True)
        per_row = gaussian_log_density(true, mean, std)
        return np.bincount(owner, weights=per_row, minlength=seqs.n_sequences)

    # ---------------------------------------------------------------- sample

    @validate_params(SAMPLE_PARAMETERS, prefer_skip_nested_validation=True)
    def sample(self, X, n_steps, *, noise_scale=0.0, random_state=None):
        """Generate ``n_steps`` frames after each seed sequence in ``X``.

        The seed runs through the network; then each output is fed back as
        the next input (the paper seeds with 50 real frames).

        Parameters
        ----------
        X : array-like of shape (n_sequences, n_timesteps, n_features) or list \
                of 2D arrays
            Seed sequences. A 2D X is (n_samples, n_features): seeds of one step.
        n_steps : int
            Number of frames to generate, at least 1.
        noise_scale : float, default=0.0
            0 generates deterministically, as in the paper: each frame is the
            predicted mean. A positive value draws every generated frame from
            a Gaussian around the mean before it is fed back, with the
            network's predicted standard deviation times ``noise_scale`` for
            ``loss="gaussian"``, and ``noise_scale * residual_std_`` (the
            per-output residual standard deviation on the training data) for
            ``loss="squared_error"``.
        random_state : int, RandomState instance or None, default=None
            Seeds the noise; unused when ``noise_scale == 0``.

        Returns
        -------
        frames : ndarray of shape (n_sequences, n_steps, n_features), float64
        """
        check_is_fitted(self)
        self._check_feeds_back()
        seqs = check_sequences(self, X, reset=False)
        shape = dict(batch_size=self._inference_batch(), chunk_length=self._chunk_length())
        module = devices.as_float64(self.module_)
        generator = devices.make_generator(_seed_from(random_state)) if noise_scale else None
        with devices.torch_threads(self.n_threads):
            if noise_scale and self._is_gaussian():
                frames = inference.generate_sampled(
                    module, seqs.padded, seqs.lengths, int(n_steps),
                    noise_scale=float(noise_scale), generator=generator, **shape,
                )
            else:
                noise_std = noise_scale * self.residual_std_ if noise_scale else None
                frames = inference.generate(
                    module, seqs.padded, seqs.lengths, int(n_steps),
                    noise_std=noise_std, generator=generator, **shape,
                )
        return check_finite_outputs(frames, "generated frames")

    def _check_feeds_back(self):
        if self.n_outputs_ != self.n_features_in_:
            raise ValueError(
                "sample() feeds each output back as the next input, but this model "
                f"has {self.n_outputs_} output(s) for {self.n_features_in_} input "
                "feature(s); fit with y=None (next-step training) or with targets "
                "as wide as X."
            )

    # ----------------------------------------------------------- persistence

    def __getstate__(self):
        # A copy: BaseEstimator hands back the instance's own __dict__, and the
        # edits below must not move the live model to the CPU.
        state = dict(super().__getstate__())
        module = state.get("module_")
        if module is not None and devices.module_device(module).type != "cpu":
            # Pickles always hold CPU tensors, so they load without CUDA.
            state["module_"] = devices.to_cpu_copy(module)
            state["_optimizer_state"] = None
        state["_skgru_version"] = __version__
        return state

    def __setstate__(self, state):
        saved = state.pop("_skgru_version", None)
        if saved is not None and saved != __version__:
            warnings.warn(
                f"This {type(self).__name__} was saved by skgru {saved} and is loaded "
                f"by skgru {__version__}; it may not behave the same.",
                VersionMismatchWarning,
            )
        # Models saved before the attribute was renamed.
        if "_target_kind" in state:
            state["_target_type"] = state.pop("_target_kind")
        for name, value in self._parameters_added.items():
            state.setdefault(name, value)
        super().__setstate__(state)
        module = getattr(self, "module_", None)
        if module is not None:
            target = devices.device_after_load(self.device)
            if target.type != "cpu":
                self.module_ = module.to(target)
