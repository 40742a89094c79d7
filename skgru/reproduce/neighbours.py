"""A nearest-neighbour continuation and its blend with the ridge AR: lookup baselines.

Both expose the interface of :mod:`skgru.forecasting.metrics` (``next_step`` and
``rollout``), like :mod:`skgru.forecasting.baselines`, and ``next_frames``,
which predicts one frame after each window of a batch: the blend is built on
it.
"""

import itertools

import numpy as np
from sklearn.neighbors import NearestNeighbors

from ..forecasting.metrics import teacher_forced_mse


def _windows(frames, length):
    """Every window of ``length`` consecutive frames, (n_windows, length, d)."""
    n = frames.shape[0] - length + 1
    return frames[np.arange(n)[:, None] + np.arange(length)[None, :]]


def _history_padded(frames, length):
    # Steps with fewer than ``length`` frames behind them see the first frame
    # repeated; the protocol never scores them (50 frames of context).
    return np.concatenate([np.repeat(frames[:1], length - 1, axis=0), frames])


class _NextFrameModel:
    """``next_step`` and ``rollout`` from ``next_frames`` and ``history``."""

    history = 1

    def next_step(self, frames):
        frames = np.asarray(frames, dtype=np.float64)
        return self.next_frames(_windows(_history_padded(frames, self.history), self.history))

    def rollout(self, seeds, n_steps):
        seeds = np.asarray(seeds, dtype=np.float64)
        past = seeds[:, -self.history :]
        out = np.empty((seeds.shape[0], n_steps, seeds.shape[2]))
        for t in range(n_steps):
            out[:, t] = self.next_frames(past)
            past = np.concatenate([past[:, 1:], out[:, t : t + 1]], axis=1)
        return out


class NearestNeighbourContinuation(_NextFrameModel):
    """Continue a motion as its nearest training windows continued.

    A window of ``window`` frames is described relative to its last frame
    (each frame minus the last), so that a pose anywhere moving the same way
    matches; the prediction is the current frame plus the mean next change
    of the ``n_neighbors`` training windows closest to it.

    Parameters
    ----------
    window : int
        Frames that describe the current state.
    n_neighbors : int
        Training windows averaged.
    """

    def __init__(self, window, n_neighbors):
        self.window = int(window)
        self.n_neighbors = int(n_neighbors)

    @property
    def history(self):
        return self.window

    @property
    def name(self):
        return f"nearest neighbours ({self.window}-frame windows, {self.n_neighbors} neighbours)"

    def _describe(self, windows):
        return (windows - windows[:, -1:]).reshape(windows.shape[0], -1)

    def fit(self, sequences):
        keys, changes = [], []
        for frames in sequences:
            frames = np.asarray(frames, dtype=np.float64)
            if frames.shape[0] <= self.window:
                continue
            windows = _windows(frames[:-1], self.window)
            keys.append(self._describe(windows))
            changes.append(frames[self.window :] - frames[self.window - 1 : -1])
        if not keys:
            raise ValueError(f"No training sequence is longer than window={self.window}.")
        self.changes_ = np.concatenate(changes)
        self.index_ = NearestNeighbors(n_neighbors=self.n_neighbors).fit(np.concatenate(keys))
        return self

    def next_frames(self, windows):
        """The frame after each of ``windows`` (n, window, d)."""
        _, neighbours = self.index_.kneighbors(self._describe(windows))
        return windows[:, -1] + self.changes_[neighbours].mean(axis=1)


class RidgeARFrames(_NextFrameModel):
    """A fitted :class:`~skgru.forecasting.RidgeAR` seen through ``next_frames``."""

    def __init__(self, ridge):
        self.ridge = ridge
        self.history = ridge.order

    def next_frames(self, windows):
        return self.ridge.model_.predict(windows.reshape(windows.shape[0], -1))


class Blend(_NextFrameModel):
    """The mean of several models' next frames; a rollout feeds the mean back."""

    def __init__(self, models, name):
        self.models = list(models)
        self.name = name
        self.history = max(m.history for m in self.models)

    def next_frames(self, windows):
        return np.mean([m.next_frames(windows[:, -m.history :]) for m in self.models], axis=0)


def select_neighbours(train, validation, *, windows=(5, 10, 20), n_neighbors=(1, 5, 20, 50)):
    """Choose the window and number of neighbours by the validation tail's next-step error.

    Returns
    -------
    best : tuple of (window, n_neighbors)
    scores : list of dict
        One entry per candidate: ``window``, ``n_neighbors`` and ``next_step``
        (the validation error).
    """
    scores = []
    for window, k in itertools.product(windows, n_neighbors):
        model = NearestNeighbourContinuation(window, k).fit(train)
        scores.append(
            {
                "window": window,
                "n_neighbors": k,
                "next_step": teacher_forced_mse(model.next_step, validation),
            }
        )
    best = min(scores, key=lambda s: s["next_step"])
    return (best["window"], best["n_neighbors"]), scores
