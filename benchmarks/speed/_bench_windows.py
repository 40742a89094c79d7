"""One long recording: fitting truncated windows of 100 against the whole sequence at once."""

from skgru import GRUSequenceRegressor

from . import _workloads as work
from ._results import Case, Measured
from ._timing import interleaved

NAME = "long_sequence"
WORKLOAD = "one long sequence"
WINDOWED, WHOLE = "window_length=100", "window_length=None"


def measure(sizes):
    """Time both fits of one ``sizes.long_frames``-frame recording, interleaved."""
    recording = work.motion_like(sizes.long_frames)[None]
    cases = {}
    for setting, window in ((WINDOWED, 100), (WHOLE, None)):
        model = work.skgru_regressor(
            GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.long_epochs, window_length=window
        )
        cases[Case(WORKLOAD, "skgru", "gru", setting)] = work.quiet(
            lambda m=model: m.fit(recording)
        )
    steps = (sizes.long_frames - 1) * sizes.long_epochs
    return Measured(interleaved(cases, sizes.repeats), {"steps": steps})


def summarise(measured, summary):
    """One row: the whole sequence against windows, with both speeds in steps/s."""
    times, steps = measured.times, measured.info["steps"]
    windowed, whole = (Case(WORKLOAD, "skgru", "gru", s) for s in (WINDOWED, WHOLE))

    def speed(case):
        return f"{steps / times[case]['wall_median'] / 1e3:.2f}k"

    summary.compare(
        WORKLOAD,
        f"fit {WHOLE} / {WINDOWED}",
        times,
        whole,
        windowed,
        baseline_name=WINDOWED,
        note=f"{speed(whole)} vs {speed(windowed)} steps/s",
    )
