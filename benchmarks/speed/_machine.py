"""The machine a benchmark ran on: processor, library versions, thread settings, load."""

import os
import platform
from importlib.metadata import PackageNotFoundError, version

import torch

PACKAGES = ("skgru", "torch", "numpy", "scipy", "scikit-learn", "skorch", "joblib")
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(name):
    try:
        return version(name)
    except PackageNotFoundError:
        # A missing package is reported as such, not raised.
        return None


def load_average():
    """The 1, 5 and 15-minute load averages, or None where the system has none."""
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def environment():
    """The machine, the library versions and every thread setting in force."""
    return {
        "cpu": _cpu_model(),
        "logical_cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": {name: _version(name) for name in PACKAGES},
        "torch_threads": torch.get_num_threads(),
        "torch_interop_threads": torch.get_num_interop_threads(),
        "thread_env": {key: os.environ.get(key) for key in THREAD_VARIABLES},
        "mkl": torch.backends.mkl.is_available(),
        "mkldnn": torch.backends.mkldnn.is_available(),
        "load_average_at_start": load_average(),
    }
