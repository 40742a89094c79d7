"""Scoring next-frame models of motion, and the baselines they must beat.

A model enters as a *forecaster*: ``next_step(frames)`` predicts each next
frame of one sequence from the real frames before it, and
``rollout(seeds, n_steps)`` generates frames from each seed, feeding back its
own outputs. :mod:`~skgru.forecasting.metrics` scores any forecaster;
:class:`ZeroVelocity` and :class:`RidgeAR` are the baselines;
:class:`PipelineForecaster` makes a fitted motion pipeline a forecaster; and
:func:`protocol_data` splits the MIT walking data by its benchmark protocol
(:mod:`~skgru.forecasting.mit_protocol`).
"""

from . import metrics
from .baselines import RidgeAR, ZeroVelocity, select_ridge_ar
from .forecaster import PipelineForecaster
from .mit_protocol import ProtocolData, protocol_data

__all__ = [
    "PipelineForecaster",
    "ProtocolData",
    "RidgeAR",
    "ZeroVelocity",
    "metrics",
    "protocol_data",
    "select_ridge_ar",
]
