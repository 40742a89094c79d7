"""W1 and W2 fits: skgru against the torch loop and skorch, and the two GRU formulations.

All cases of a workload are timed in one interleaved comparison, so every
ratio of its summary (against the baselines, between the formulations, the
one-epoch fit) compares cases that shared the machine's state.
"""

from skgru import GRUSequenceRegressor, TanhSequenceRegressor

from . import _baselines as base
from . import _workloads as work
from ._results import Case, Measured, ratio
from ._timing import interleaved

NAME = "fit"
WORKLOADS = ("W1", "W2")
CELLS = {"gru": GRUSequenceRegressor, "tanh": TanhSequenceRegressor}
BASELINES = ("torch loop", "skorch")
# The paper's reset-before GRU: through skgru, and as the per-step autograd loop.
RESET_BEFORE = "reset_after=False"
EAGER = "reset-before, autograd per step"
ONE_EPOCH = "1 epoch"


def _cases(workload, X, y, windows, *, hidden_size, batch_size, epochs, window_length):
    """The cases of one workload: skgru, the torch loop and skorch, both cells."""
    shape = {"hidden_size": hidden_size, "batch_size": batch_size, "epochs": epochs}
    cases = {}
    for cell, cls in CELLS.items():
        model = work.skgru_regressor(
            cls, hidden_size, batch_size, epochs, window_length=window_length
        )
        cases[Case(workload, "skgru", cell)] = work.quiet(lambda m=model: m.fit(X, y))
        cases[Case(workload, "torch loop", cell)] = lambda c=cell: base.torch_loop_fit(
            c, *windows, **shape
        )
        cases[Case(workload, "skorch", cell)] = lambda c=cell: base.skorch_fit(c, *windows, **shape)
    paper = work.skgru_regressor(
        GRUSequenceRegressor,
        hidden_size,
        batch_size,
        epochs,
        window_length=window_length,
        reset_after=False,
    )
    cases[Case(workload, "skgru", "gru", RESET_BEFORE)] = work.quiet(lambda: paper.fit(X, y))
    cases[Case(workload, "torch loop", "gru", EAGER)] = lambda: base.torch_loop_fit(
        "paper-eager", *windows, **shape
    )
    return cases


def measure(sizes):
    """Time W1 and W2, each in its own interleaved comparison."""
    X1, y1 = work.memory_task(sizes.w1_sequences)
    w1 = _cases(
        "W1",
        X1,
        y1,
        (X1, y1),
        hidden_size=7,
        batch_size=20,
        epochs=sizes.w1_epochs,
        window_length=None,
    )
    recording = work.motion_like(sizes.w2_frames)
    windows = work.next_step_windows(recording, 100)
    w2 = _cases(
        "W2",
        recording[None],
        None,
        windows,
        hidden_size=sizes.hidden_w2,
        batch_size=8,
        epochs=sizes.w2_epochs,
        window_length=100,
    )
    # A one-epoch fit shows what skgru does once per fit (input checks, target
    # standardisation, the residuals of the final model for residual_std_).
    one_epoch = work.skgru_regressor(GRUSequenceRegressor, sizes.hidden_w2, 8, 1, window_length=100)
    w2[Case("W2", "skgru", "gru", ONE_EPOCH)] = work.quiet(lambda: one_epoch.fit(recording[None]))
    w2[Case("W2", "torch loop", "gru", ONE_EPOCH)] = lambda: base.torch_loop_fit(
        "gru", *windows, hidden_size=sizes.hidden_w2, batch_size=8, epochs=1
    )
    steps = {
        "W1": X1.shape[0] * X1.shape[1] * sizes.w1_epochs,
        "W2": (len(recording) - 1) * sizes.w2_epochs,
    }
    times = {**interleaved(w1, sizes.repeats), **interleaved(w2, sizes.repeats)}
    return Measured(times, {"steps": steps})


def _against_baselines(summary, times, workload, steps):
    """skgru against the torch loop and skorch, and skorch against the loop, per cell."""
    section = f"{workload} fit"

    def speed(case):
        return f"{steps / times[case]['wall_median'] / 1e3:.1f}k"

    for cell in CELLS:
        ours, loop = Case(workload, "skgru", cell), Case(workload, "torch loop", cell)
        for tool in BASELINES:
            other = Case(workload, tool, cell)
            summary.compare(
                section,
                f"skgru {cell} / {other.label}",
                times,
                ours,
                other,
                note=f"{speed(ours)} vs {speed(other)} steps/s",
            )
        skorch = Case(workload, "skorch", cell)
        summary.compare(section, f"skorch {cell} / torch loop {cell}", times, skorch, loop)
        summary.target(f"{workload} {cell}: skgru fit / torch loop", ratio(times, ours, loop), 1.05)
        if workload == "W1":
            summary.target(f"W1 {cell}: skgru fit / skorch fit", ratio(times, ours, skorch), 1.0)


def _formulations(summary, times, workload):
    """The reset-before GRU against torch's fused one, through skgru and in the torch loop."""
    section = f"{workload} fit"
    fused, paper = Case(workload, "skgru", "gru"), Case(workload, "skgru", "gru", RESET_BEFORE)
    first = times[paper]["first_wall"]
    summary.compare(
        section,
        "skgru reset_after=False / reset_after=True",
        times,
        paper,
        fused,
        note=f"first call {first:.3g} s (no compilation)",
    )
    summary.compare(
        section,
        "reset-before GRU, autograd per step / nn.GRU (torch loops)",
        times,
        Case(workload, "torch loop", "gru", EAGER),
        Case(workload, "torch loop", "gru"),
        note="the per-step loop that the hand-written backward replaces",
    )
    summary.target(
        f"{workload}: reset_after=False / reset_after=True", ratio(times, paper, fused), 1.3
    )
    # A first call within 3x of the median rules out a compile of seconds.
    summary.target(
        f"{workload}: reset_after=False first fit / its median fit (no compile)",
        first / times[paper]["wall_median"],
        3.0,
    )


def _one_epoch(summary, times):
    """W2 in one epoch: skgru's once-per-fit work, undiluted by epochs."""
    loop = Case("W2", "torch loop", "gru", ONE_EPOCH)
    summary.compare(
        "W2 fit",
        "1 epoch: skgru gru / torch loop gru",
        times,
        Case("W2", "skgru", "gru", ONE_EPOCH),
        loop,
        baseline_name="torch loop gru, 1 epoch",
        note="what skgru does once per fit, undiluted by epochs",
    )


def summarise(measured, summary):
    """Rows and targets of both workloads, in the table's order."""
    for workload in WORKLOADS:
        _against_baselines(summary, measured.times, workload, measured.info["steps"][workload])
        _formulations(summary, measured.times, workload)
        if workload == "W2":
            _one_epoch(summary, measured.times)
