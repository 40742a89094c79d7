"""Data sets: the MIT walking motion capture and synthetic sequence tasks."""

from ._adding_problem import make_adding_problem
from ._memory_task import make_memory_task
from ._mit_walking import (
    MIT_WALKING_SHA256,
    MIT_WALKING_URL,
    fetch_mit_walking,
    get_mit_walking_path,
    load_mit_walking,
)

__all__ = [
    "MIT_WALKING_SHA256",
    "MIT_WALKING_URL",
    "fetch_mit_walking",
    "get_mit_walking_path",
    "load_mit_walking",
    "make_adding_problem",
    "make_memory_task",
]
