"""Data sets: motion capture (MIT walking, CMU motion prediction) and synthetic sequence tasks."""

from ._adding_problem import make_adding_problem
from ._cmu_motion_prediction import (
    CMU_MOTION_PREDICTION_URL,
    cmu_from_model,
    cmu_to_model,
    fetch_cmu_motion_prediction,
    get_cmu_motion_prediction_path,
    load_cmu_motion_prediction,
)
from ._memory_task import make_memory_task
from ._mit_figures import render_mit_examples
from ._mit_walking import (
    MIT_WALKING_SHA256,
    MIT_WALKING_URL,
    fetch_mit_walking,
    get_mit_walking_path,
    load_mit_walking,
)

__all__ = [
    "CMU_MOTION_PREDICTION_URL",
    "MIT_WALKING_SHA256",
    "MIT_WALKING_URL",
    "cmu_from_model",
    "cmu_to_model",
    "fetch_cmu_motion_prediction",
    "fetch_mit_walking",
    "get_cmu_motion_prediction_path",
    "get_mit_walking_path",
    "load_cmu_motion_prediction",
    "load_mit_walking",
    "make_adding_problem",
    "make_memory_task",
    "render_mit_examples",
]
