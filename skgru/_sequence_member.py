"""What :class:`~skgru.SeedEnsembleRegressor` asks of its members beyond scikit-learn's API.

A member is a fitted :class:`~skgru.GRUSequenceRegressor` or
:class:`~skgru.TanhSequenceRegressor`. Besides ``fit``, ``predict`` and the
input attributes, the ensemble combines the members at a level below those:
their outputs at every scored step, and their networks inside one generation
loop. :class:`SequenceMember` names the four private methods it calls for
that, which the regressors' base class implements; nothing else of a
member's internals is read.
"""

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Generation:
    """What generating from a fitted member takes: its network and the loop's settings.

    Attributes
    ----------
    network : SequenceNetwork
        The fitted network in float64 (a copy when it trained in float32).
    fixed_std : ndarray of shape (n_outputs,) or None
        The standard deviation of a network that outputs none (its training
        residuals'); None for a Gaussian network.
    residual_autocorrelation : ndarray of shape (n_outputs,)
        The member's ``residual_autocorrelation_``.
    error_correlation : ndarray of shape (n_outputs,) or None
        The ``rho`` of the member's first-order autoregressive error model
        (``error_model="ar1"``), None for independent errors.
    error_model_automatic : bool
        Whether the error model is that of ``error_model="auto"``, which a
        ``noise_correlation`` asked of ``sample`` replaces.
    batch_size : int
        Sequences per batch.
    chunk_length : int
        Steps per chunk, which bounds torch's memory.
    n_threads : int or None
        The member's ``n_threads``, for :func:`~skgru._nn.devices.torch_threads`.
    """

    network: object
    fixed_std: object
    residual_autocorrelation: object
    error_correlation: object
    error_model_automatic: bool
    batch_size: int
    chunk_length: int
    n_threads: object


def sampling_noise(generations, noise_correlation, noise_scale):
    """The generations and the per-output noise correlation that ``sample`` draws with.

    The correlation is None for independent draws, and without noise
    (``noise_scale == 0``), where there are no draws to correlate and the
    mean path keeps each member's error model. See
    :func:`noise_correlations` and :func:`with_noise_correlation`.
    """
    correlation = noise_correlations(generations, noise_correlation) if noise_scale else None
    return with_noise_correlation(generations, correlation), correlation


def noise_correlations(generations, noise_correlation):
    """The per-output ``noise_correlation`` that ``sample`` draws with, or None.

    "fitted" is the members' mean ``residual_autocorrelation_``; a number
    is every output's; 0 (or all zeros) is None, independent draws.
    """
    if isinstance(noise_correlation, str):
        correlation = np.mean([g.residual_autocorrelation for g in generations], axis=0)
    else:
        width = len(generations[0].residual_autocorrelation)
        correlation = np.full(width, float(noise_correlation))
    return correlation if np.any(correlation != 0) else None


def with_noise_correlation(generations, correlation):
    """``generations`` as ``sample`` draws them with a noise ``correlation``.

    ``correlation`` is what :func:`noise_correlations` returned for
    ``generations``. A member with an error model carries its errors over in
    its own distribution; correlated draws around it would count the
    correlation twice. So with a correlation, a member whose error model
    ``"auto"`` chose draws around its network's own means instead, and one
    given ``error_model="ar1"`` is refused.
    """
    if correlation is None:
        return generations
    if any(g.error_correlation is not None and not g.error_model_automatic for g in generations):
        raise ValueError(
            "noise_correlation must be 0 for a model with error_model='ar1': its "
            "distribution already carries each error over to the next frame; use "
            "error_model='independent' (or 'auto') to draw correlated noise instead."
        )
    return [replace(g, error_correlation=None) for g in generations]


class SequenceMember(Protocol):
    """The private methods of a fitted member that an ensemble calls."""

    def _predict_sequences(self, seqs, return_std=False):
        """``predict`` of validated sequences (``check_sequences(member, X, reset=False)``).

        Returns what ``predict(X, return_std)`` returns for the ``X`` they
        were validated from.
        """

    def _scored_rows(self, seqs, y, method, with_std=False):
        """Targets and outputs (and stds) at every scored step, and the sequence of each.

        ``seqs`` are validated sequences (``check_sequences(member, X,
        reset=False)``), ``y`` the targets as ``score`` takes them and
        ``method`` the public method's name, for the messages. Returns the
        tuple ``(true, pred[, std], owner)`` of row arrays.
        """

    def _scored_mixture(self, seqs, y, method):
        """Targets and the predictive mixture at every scored step, and the sequence of each.

        As :meth:`_scored_rows`; returns ``(true, log_weights, means, stds,
        owner)``, the mixture's rows of shapes (m, K), (m, K, d) and (m, K, d):
        one component for a network that outputs a single Gaussian or none.
        """

    def _generation(self):
        """The :class:`Generation` of this member; raises if its outputs cannot be fed back."""

    def _check_score_samples(self):
        """True if ``score_samples`` applies to this member, else raise AttributeError."""
