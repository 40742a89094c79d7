"""Data sets: the MIT walking motion capture and synthetic sequence tasks."""

from ._memory_task import make_memory_task
from ._mit_walking import fetch_mit_walking, load_mit_walking

__all__ = ["fetch_mit_walking", "load_mit_walking", "make_memory_task"]
