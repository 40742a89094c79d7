"""The bookkeeping of a training run: its history, and when to stop it."""

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrainingHistory:
    """What the epochs of a fit (and of the fits it continues) recorded.

    Attributes
    ----------
    loss_curve : list of float
        The mean training loss of each epoch.
    validation_scores : list of float
        The validation R^2 of each epoch, with early stopping.
    n_iter : int
        The number of completed epochs.
    """

    loss_curve: list = field(default_factory=list)
    validation_scores: list = field(default_factory=list)
    n_iter: int = 0

    def record(self, loss, validation_score=None):
        self.n_iter += 1
        self.loss_curve.append(loss)
        if validation_score is not None:
            self.validation_scores.append(validation_score)


class StoppingMonitor:
    """Stops training after ``n_iter_no_change`` epochs without progress.

    Progress is a training loss lower than the best so far by more than
    ``tol`` or, with ``early_stopping``, a validation score higher than the
    best by more than ``tol`` (scikit-learn's rule in ``MLPRegressor``). With
    early stopping, the weights of the best-scoring epoch are kept so that the
    fit can end on them, and ``best_epoch`` counts the epochs up to it (0: the
    weights that training started from). It stops no sooner than after
    ``min_epochs`` epochs, however long the scores stall.
    """

    def __init__(self, *, tol, n_iter_no_change, early_stopping, min_epochs=0):
        self.tol = tol
        self.n_iter_no_change = n_iter_no_change
        self.early_stopping = early_stopping
        self.min_epochs = min_epochs
        self.best_loss = np.inf
        self.best_score = -np.inf
        self.best_weights = None
        self.best_epoch = 0
        self.n_epochs = 0
        self.n_stalled = 0
        self.converged = False

    def start(self, validation_score, weights):
        """Take the score and the weights that training starts from as the best so far."""
        self.best_score = validation_score
        self.best_weights = weights

    def update(self, loss, validation_score=None, weights=None):
        """Take one epoch's results; return whether to stop.

        ``weights`` is a callable returning a copy of the current weights,
        called only when the validation score is the best so far.
        """
        self.n_epochs += 1
        if self.early_stopping:
            improved = validation_score > self.best_score + self.tol
            if validation_score > self.best_score:
                self.best_score = validation_score
                self.best_weights = weights()
                self.best_epoch = self.n_epochs
        else:
            improved = loss < self.best_loss - self.tol
            self.best_loss = min(self.best_loss, loss)
        self.n_stalled = 0 if improved else self.n_stalled + 1
        self.converged = (
            self.n_stalled >= self.n_iter_no_change and self.n_epochs >= self.min_epochs
        )
        return self.converged

    def restart(self):
        """Count stalled epochs afresh (after the learning rate was lowered)."""
        self.n_stalled = 0
        self.converged = False


class LearningRateSchedule:
    """The learning rate of each epoch.

    ``"constant"`` keeps ``initial``; ``"cosine"`` decays it along half a
    cosine over ``n_epochs`` epochs, so that the last epochs take small steps
    that settle the weights; ``"adaptive"`` keeps it while training makes
    progress and divides it by 5 each time it stalls (as scikit-learn's
    ``MLPRegressor`` does), until it falls below 1e-6 of its initial value.
    """

    def __init__(self, schedule, initial, n_epochs):
        self.schedule = schedule
        self.initial = initial
        self.n_epochs = n_epochs
        self.current = initial

    def rate(self, epoch):
        if self.schedule == "cosine":
            self.current = self.initial * 0.5 * (1.0 + math.cos(math.pi * epoch / self.n_epochs))
        return self.current

    def reduce_on_plateau(self):
        """Lower the rate where the schedule says so; False means stop training."""
        if self.schedule != "adaptive" or self.current / 5.0 < 1e-6 * self.initial:
            return False
        self.current /= 5.0
        return True
