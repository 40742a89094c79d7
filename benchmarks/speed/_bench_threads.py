"""``n_threads=2`` against 1 for fit (W1, W2) and predict, and float64 against float32 weights."""

import warnings

import numpy as np

from skgru import GRUSequenceRegressor

from . import _workloads as work
from ._results import Case, Measured
from ._timing import interleaved

NAME = "threads_and_dtype"
SECTION = "threads and dtype"


def _threads(n):
    return f"n_threads={n}"


def _dtype(name):
    return f"dtype={name}"


def predict_workload(n_sequences, n_frames):
    """The workload of the predict cases, e.g. ``"predict 10 x 3800 frames"``."""
    return f"predict {n_sequences} x {n_frames} frames"


def _fit_cases(sizes, X1, y1, recording):
    cases = {}
    for threads in (1, 2):
        w1 = work.skgru_regressor(
            GRUSequenceRegressor, 7, 20, sizes.threads_w1_epochs, n_threads=threads
        )
        cases[Case("W1 fit", "skgru", "gru", _threads(threads))] = work.quiet(
            lambda m=w1: m.fit(X1, y1)
        )
        w2 = work.skgru_regressor(
            GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.threads_w2_epochs, n_threads=threads
        )
        cases[Case("W2 fit", "skgru", "gru", _threads(threads))] = work.quiet(
            lambda m=w2: m.fit(recording)
        )
    return cases


def measure(sizes):
    """Time every case in one interleaved comparison."""
    X1, y1 = work.memory_task(sizes.w1_sequences)
    recording = work.motion_like(sizes.w2_frames)[None]
    long_input = np.repeat(recording, sizes.threads_predict_sequences, axis=0)
    cases = _fit_cases(sizes, X1, y1, recording)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fitted = GRUSequenceRegressor(hidden_size=sizes.hidden_w2, max_iter=1, random_state=0).fit(
            recording
        )
    predict = predict_workload(*long_input.shape[:2])
    for threads in (1, 2):
        cases[Case(predict, "skgru", "gru", _threads(threads))] = lambda t=threads: (
            fitted.set_params(n_threads=t).predict(long_input)
        )
    for dtype in ("float64", "float32"):
        model = work.skgru_regressor(
            GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.threads_w2_epochs, dtype=dtype
        )
        cases[Case("W2 fit", "skgru", "gru", _dtype(dtype))] = work.quiet(
            lambda m=model: m.fit(recording)
        )
    info = {"predict_shape": list(long_input.shape[:2])}
    return Measured(interleaved(cases, sizes.repeats), info)


def summarise(measured, summary):
    """One row per pair: two threads against one, float64 against float32."""
    predict = predict_workload(*measured.info["predict_shape"])
    pairs = [(workload, _threads(2), _threads(1)) for workload in ("W1 fit", "W2 fit", predict)]
    pairs.append(("W2 fit", _dtype("float64"), _dtype("float32")))
    for workload, setting, baseline in pairs:
        summary.compare(
            SECTION,
            f"{workload}, {setting} / {baseline}",
            measured.times,
            Case(workload, "skgru", "gru", setting),
            Case(workload, "skgru", "gru", baseline),
            baseline_name=f"{workload}, {baseline}",
        )
