"""Time skgru against the torch loop a user would write, and against skorch.

Usage::

    python -m benchmarks.run [--quick] [--out DIR] [--repeats N]

Writes ``DIR/benchmarks.json`` (every timing, the machine, the versions and
thread settings) and ``DIR/benchmarks.md`` (the table), and prints the table.
The default ``DIR`` is ``benchmarks/results/``. ``--quick`` runs every
benchmark at tiny sizes, to check that the command works, not to measure.

Every comparison runs in one process, its cases interleaved round by round,
and reports medians; the targets are ratios between cases of one run, so they
hold on any machine as long as the machine does not change within the run.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from . import _baselines as base
from . import _workloads as work
from ._timing import interleaved, once

ROOT = Path(__file__).resolve().parent
DEFAULT_OUT = ROOT / "results"


# ----------------------------------------------------------------- machine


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
        from importlib.metadata import version

        return version(name)
    except Exception:  # noqa: BLE001 - a missing package is reported, not raised
        return None


def environment():
    """The machine, the library versions and every thread setting in force."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {
        "cpu": _cpu_model(),
        "logical_cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": {
            name: _version(name)
            for name in ("skgru", "torch", "numpy", "scipy", "scikit-learn", "skorch", "joblib")
        },
        "torch_threads": torch.get_num_threads(),
        "torch_interop_threads": torch.get_num_interop_threads(),
        "thread_env": {
            key: os.environ.get(key)
            for key in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
        },
        "mkl": torch.backends.mkl.is_available(),
        "mkldnn": torch.backends.mkldnn.is_available(),
        "load_average_at_start": list(load) if load else None,
    }


# -------------------------------------------------------------- skgru fits


def _skgru(cls, hidden_size, batch_size, epochs, **params):
    """A regressor that runs exactly ``epochs`` epochs, configured like the hand loop.

    No gradient clipping (the hand loop has none), no early stop, one thread.
    """
    return cls(
        hidden_size=hidden_size,
        batch_size=batch_size,
        max_iter=epochs,
        n_iter_no_change=epochs,
        tol=0.0,
        max_grad_norm=None,
        learning_rate_init=0.01,
        random_state=0,
        **params,
    )


def _quiet(run):
    def call():
        with warnings.catch_warnings():
            # Fixed epoch counts never converge by the estimator's criterion.
            warnings.simplefilter("ignore")
            run()

    return call


def _fit_cases(X, y, windows, *, hidden_size, batch_size, epochs, window_length):
    """Cases of one fit workload: skgru, the torch loop and skorch, both cells."""
    from skgru import GRUSequenceRegressor, TanhSequenceRegressor

    loop_X, loop_y = windows
    cases = {}
    for cell, cls in (("gru", GRUSequenceRegressor), ("tanh", TanhSequenceRegressor)):
        model = _skgru(cls, hidden_size, batch_size, epochs, window_length=window_length)
        cases[f"skgru {cell}"] = _quiet(lambda m=model: m.fit(X, y))
        cases[f"torch loop {cell}"] = lambda c=cell: base.torch_loop_fit(
            c, loop_X, loop_y, hidden_size=hidden_size, batch_size=batch_size, epochs=epochs)
        cases[f"skorch {cell}"] = lambda c=cell: base.skorch_fit(
            c, loop_X, loop_y, hidden_size=hidden_size, batch_size=batch_size, epochs=epochs)
    paper = _skgru(GRUSequenceRegressor, hidden_size, batch_size, epochs,
                   window_length=window_length, reset_after=False)
    cases["skgru gru reset_after=False"] = _quiet(lambda: paper.fit(X, y))
    cases["torch loop reset-before gru, autograd per step"] = lambda: base.torch_loop_fit(
        "paper-eager", loop_X, loop_y, hidden_size=hidden_size, batch_size=batch_size,
        epochs=epochs)
    return cases


def bench_fit(sizes):
    """W1 and W2: skgru fit against the torch loop and skorch, both cells."""
    X1, y1 = work.memory_task(sizes.w1_sequences)
    w1 = _fit_cases(X1, y1, (X1, y1), hidden_size=7, batch_size=20,
                    epochs=sizes.w1_epochs, window_length=None)
    recording = work.motion_like(sizes.w2_frames)
    windows = work.next_step_windows(recording, 100)
    w2 = _fit_cases(recording[None], None, windows, hidden_size=sizes.hidden_w2,
                    batch_size=8, epochs=sizes.w2_epochs, window_length=100)
    # A one-epoch fit shows what skgru does once per fit (input checks, target
    # standardisation, the residuals of the final model for residual_std_).
    from skgru import GRUSequenceRegressor

    one_epoch = _skgru(GRUSequenceRegressor, sizes.hidden_w2, 8, 1, window_length=100)
    w2["skgru gru, 1 epoch"] = _quiet(lambda: one_epoch.fit(recording[None]))
    w2["torch loop gru, 1 epoch"] = lambda: base.torch_loop_fit(
        "gru", *windows, hidden_size=sizes.hidden_w2, batch_size=8, epochs=1)
    steps = {
        "W1": X1.shape[0] * X1.shape[1] * sizes.w1_epochs,
        "W2": (len(recording) - 1) * sizes.w2_epochs,
    }
    return {"W1": interleaved(w1, sizes.repeats), "W2": interleaved(w2, sizes.repeats)}, steps


# ----------------------------------------------------------------- sample


def gemm_peak(dtype, size, repeats=5):
    """FLOP/s of a large square matrix product (best of ``repeats``): the arithmetic ceiling."""
    generator = torch.Generator().manual_seed(0)
    a = torch.randn(size, size, dtype=dtype, generator=generator)
    b = torch.randn(size, size, dtype=dtype, generator=generator)
    a @ b
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t0)
    return 2.0 * size**3 / min(times)


def step_flops(cell, batch, hidden, features):
    """Multiply-adds x 2 of one generated step: input projection, recurrence, readout."""
    gates = 3 if cell == "gru" else 1
    return 2.0 * batch * (gates * hidden * (features + hidden) + features * hidden)


def bench_sample(sizes):
    """W3: seed 50 frames, generate; skgru against stepping nn.GRU by hand."""
    from skgru import GRUSequenceRegressor, TanhSequenceRegressor

    H, D = sizes.hidden_w2, 49
    recording = work.motion_like(max(sizes.w2_frames, 200))
    fit_on = recording[None]
    models = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, model in (
            ("gru", GRUSequenceRegressor(hidden_size=H, max_iter=1, random_state=0)),
            ("gru reset_after=False", GRUSequenceRegressor(
                hidden_size=H, max_iter=1, reset_after=False, random_state=0)),
            ("tanh", TanhSequenceRegressor(hidden_size=H, max_iter=1, random_state=0)),
        ):
            models[name] = model.fit(fit_on)
    rnn, readout = base.stepping_module(D, H)
    rng = np.random.default_rng(0)
    n_steps = sizes.w3_steps
    results = {}
    for batch in sizes.w3_batches:
        starts = rng.integers(0, len(recording) - 50, size=batch)
        seeds = np.stack([recording[s : s + 50] for s in starts])
        cases = {f"skgru {name}": (lambda m=m, s=seeds: m.sample(s, n_steps))
                 for name, m in models.items()}
        cases["torch loop, nn.GRU stepped with T=1"] = (
            lambda s=seeds: base.torch_loop_generate(rnn, readout, s, n_steps))
        results[f"batch {batch}"] = interleaved(cases, sizes.repeats)
    peak = {
        "float64": gemm_peak(torch.float64, sizes.gemm_size),
        "float32": gemm_peak(torch.float32, sizes.gemm_size),
    }
    return results, peak, n_steps


# ---------------------------------------------------- windows, threads, dtype


def bench_long_sequence(sizes):
    """One long recording: truncated windows of 100 against the whole sequence."""
    from skgru import GRUSequenceRegressor

    recording = work.motion_like(sizes.long_frames)[None]
    cases = {}
    for label, window in (("window_length=100", 100), ("window_length=None", None)):
        model = _skgru(GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.long_epochs,
                       window_length=window)
        cases[label] = _quiet(lambda m=model: m.fit(recording))
    steps = (sizes.long_frames - 1) * sizes.long_epochs
    return interleaved(cases, sizes.repeats), steps


def bench_threads_and_dtype(sizes):
    """n_threads=1 against 2 for fit (W1, W2) and predict; float64 against float32."""
    from skgru import GRUSequenceRegressor

    X1, y1 = work.memory_task(sizes.w1_sequences)
    recording = work.motion_like(sizes.w2_frames)[None]
    long_input = np.repeat(recording, sizes.threads_predict_sequences, axis=0)
    cases = {}
    for threads in (1, 2):
        w1 = _skgru(GRUSequenceRegressor, 7, 20, sizes.threads_w1_epochs, n_threads=threads)
        cases[f"W1 fit, n_threads={threads}"] = _quiet(lambda m=w1: m.fit(X1, y1))
        w2 = _skgru(GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.threads_w2_epochs,
                    n_threads=threads)
        cases[f"W2 fit, n_threads={threads}"] = _quiet(lambda m=w2: m.fit(recording))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fitted = GRUSequenceRegressor(hidden_size=sizes.hidden_w2, max_iter=1,
                                      random_state=0).fit(recording)
    for threads in (1, 2):
        cases[f"predict {long_input.shape[0]} x {long_input.shape[1]} frames, "
              f"n_threads={threads}"] = (
            lambda t=threads: fitted.set_params(n_threads=t).predict(long_input))
    for dtype in ("float64", "float32"):
        model = _skgru(GRUSequenceRegressor, sizes.hidden_w2, 8, sizes.threads_w2_epochs,
                       dtype=dtype)
        cases[f"W2 fit, dtype={dtype}"] = _quiet(lambda m=model: m.fit(recording))
    return interleaved(cases, sizes.repeats)


def bench_grid_search(sizes):
    """GridSearchCV over W1 with n_jobs=1 against n_jobs=2 (loky worker processes)."""
    import joblib
    from sklearn.model_selection import GridSearchCV

    from skgru import GRUSequenceRegressor

    X, y = work.memory_task(sizes.w1_sequences)
    estimator = _skgru(GRUSequenceRegressor, 7, 20, sizes.grid_epochs)
    grid = {"hidden_size": [6, 7], "learning_rate_init": [0.01, 0.03]}

    def search(n_jobs):
        def fit():
            with joblib.parallel_backend(sizes.grid_backend):
                GridSearchCV(estimator, grid, cv=sizes.grid_cv, n_jobs=n_jobs).fit(X, y)

        return _quiet(fit)

    cold_wall, _ = once(search(2))
    # What a worker starts with, before skgru sets its own threads.
    with joblib.parallel_backend(sizes.grid_backend):
        worker_threads = joblib.Parallel(n_jobs=2)(
            joblib.delayed(torch.get_num_threads)() for _ in range(2))
    times = interleaved({"n_jobs=1": search(1), "n_jobs=2": search(2)}, sizes.repeats)
    return times, {"first n_jobs=2 call, wall s": cold_wall,
                   "backend": sizes.grid_backend,
                   "torch threads in a fresh joblib worker": worker_threads,
                   "n_candidates x folds": len(grid["hidden_size"])
                   * len(grid["learning_rate_init"]) * sizes.grid_cv}


# ----------------------------------------------------------------- memory


def bench_memory(sizes):
    """Peak memory of predict and sample, one fresh process per measurement.

    Quick mode measures in this process instead (its numbers mean nothing),
    through the same command line, to skip the start of new processes.
    """
    import contextlib
    import io
    import tempfile

    from . import _memory

    rows = []
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "model.pkl"
        _memory.save_model(path, hidden_size=sizes.hidden_w2)
        for kind, n, length in sizes.memory_runs:
            args = [str(path), "--kind", kind, "--n", str(n), "--length", str(length)]
            if sizes.memory_in_process:
                printed = io.StringIO()
                with contextlib.redirect_stdout(printed):
                    _memory.main(args)
                text = printed.getvalue()
            else:
                command = [sys.executable, "-m", "benchmarks._memory", *args]
                done = subprocess.run(command, cwd=ROOT.parent, capture_output=True,
                                      text=True, check=False)
                if done.returncode != 0:
                    raise RuntimeError(f"memory measurement {command} failed:\n{done.stderr}")
                text = done.stdout
            rows.append(json.loads(text.strip().splitlines()[-1]))
    return rows


# ---------------------------------------------------------------- results


def _row(section, name, value, baseline_name, baseline, ratio, cpu_ratio=None,
         unit="s", note=""):
    return {"section": section, "measurement": name, "value": value, "unit": unit,
            "baseline": baseline_name, "baseline_value": baseline, "ratio": ratio,
            "cpu_ratio": cpu_ratio, "note": note}


def _ratio(times, a, b, key="wall_median"):
    return times[a][key] / times[b][key]


def summarise(fit, fit_steps, sample, peak, n_steps, long_seq, long_steps, threads, grid,
              grid_info, memory, hidden_size):
    """Rows of the table and the targets, from the raw timings."""
    rows, targets = [], []

    def target(name, value, limit, better="lower"):
        met = value <= limit if better == "lower" else value >= limit
        targets.append({"target": name, "value": value, "limit": limit,
                        "better": better, "met": bool(met)})

    for workload in ("W1", "W2"):
        t = fit[workload]
        speed = {k: fit_steps[workload] / v["wall_median"] for k, v in t.items()}
        for cell in ("gru", "tanh"):
            for other in ("torch loop", "skorch"):
                rows.append(_row(
                    f"{workload} fit", f"skgru {cell} / {other} {cell}",
                    t[f"skgru {cell}"]["wall_median"], f"{other} {cell}",
                    t[f"{other} {cell}"]["wall_median"],
                    _ratio(t, f"skgru {cell}", f"{other} {cell}"),
                    _ratio(t, f"skgru {cell}", f"{other} {cell}", "cpu_median"),
                    note=f"{speed[f'skgru {cell}'] / 1e3:.1f}k vs "
                         f"{speed[f'{other} {cell}'] / 1e3:.1f}k steps/s"))
            rows.append(_row(
                f"{workload} fit", f"skorch {cell} / torch loop {cell}",
                t[f"skorch {cell}"]["wall_median"], f"torch loop {cell}",
                t[f"torch loop {cell}"]["wall_median"],
                _ratio(t, f"skorch {cell}", f"torch loop {cell}"),
                _ratio(t, f"skorch {cell}", f"torch loop {cell}", "cpu_median")))
            target(f"{workload} {cell}: skgru fit / torch loop",
                   _ratio(t, f"skgru {cell}", f"torch loop {cell}"), 1.05)
            if workload == "W1":
                target(f"W1 {cell}: skgru fit / skorch fit",
                       _ratio(t, f"skgru {cell}", f"skorch {cell}"), 1.0)
        paper = "skgru gru reset_after=False"
        rows.append(_row(
            f"{workload} fit", "skgru reset_after=False / reset_after=True",
            t[paper]["wall_median"], "skgru gru", t["skgru gru"]["wall_median"],
            _ratio(t, paper, "skgru gru"), _ratio(t, paper, "skgru gru", "cpu_median"),
            note=f"first call {t[paper]['first_wall']:.3g} s (no compilation)"))
        eager = "torch loop reset-before gru, autograd per step"
        rows.append(_row(
            f"{workload} fit", "reset-before GRU, autograd per step / nn.GRU (torch loops)",
            t[eager]["wall_median"], "torch loop gru", t["torch loop gru"]["wall_median"],
            _ratio(t, eager, "torch loop gru"),
            _ratio(t, eager, "torch loop gru", "cpu_median"),
            note="the per-step loop that the hand-written backward replaces"))
        if workload == "W2":
            one = "skgru gru, 1 epoch"
            rows.append(_row(
                "W2 fit", "1 epoch: skgru gru / torch loop gru", t[one]["wall_median"],
                "torch loop gru, 1 epoch", t["torch loop gru, 1 epoch"]["wall_median"],
                _ratio(t, one, "torch loop gru, 1 epoch"),
                _ratio(t, one, "torch loop gru, 1 epoch", "cpu_median"),
                note="what skgru does once per fit, undiluted by epochs"))
        target(f"{workload}: reset_after=False / reset_after=True",
               _ratio(t, paper, "skgru gru"), 1.3)
        # A first call within 3x of the median rules out a compile of seconds.
        target(f"{workload}: reset_after=False first fit / its median fit (no compile)",
               t[paper]["first_wall"] / t[paper]["wall_median"], 3.0)

    for batch_label, t in sample.items():
        batch = int(batch_label.split()[-1])
        per_step = {k: v["wall_median"] / n_steps for k, v in t.items()}
        loop = "torch loop, nn.GRU stepped with T=1"
        for name in t:
            if not name.startswith("skgru"):
                continue
            rows.append(_row(
                f"W3 sample, {batch_label}", f"{name}: us per generated step",
                per_step[name] * 1e6, loop, per_step[loop] * 1e6,
                per_step[name] / per_step[loop],
                t[name]["cpu_median"] / t[loop]["cpu_median"], unit="us"))
        floor = step_flops("gru", batch, hidden_size, 49) / peak["float64"]
        rows.append(_row(
            f"W3 sample, {batch_label}", "skgru gru / arithmetic floor (float64)",
            per_step["skgru gru"] * 1e6, "floor", floor * 1e6,
            per_step["skgru gru"] / floor, unit="us",
            note=f"floor = FLOPs per step / {peak['float64'] / 1e9:.1f} GFLOP/s "
                 "(one-thread float64 GEMM peak)"))
        if batch == 1:
            target("W3 batch 1: skgru sample, us per step", per_step["skgru gru"] * 1e6, 20.0)
            target("W3 batch 1: stepping nn.GRU / skgru sample",
                   per_step[loop] / per_step["skgru gru"], 2.0, better="higher")
        else:
            target(f"W3 batch {batch}: skgru sample / arithmetic floor",
                   per_step["skgru gru"] / floor, 3.0)

    speed = {k: long_steps / v["wall_median"] for k, v in long_seq.items()}
    rows.append(_row(
        "one long sequence", "fit window_length=None / window_length=100",
        long_seq["window_length=None"]["wall_median"], "window_length=100",
        long_seq["window_length=100"]["wall_median"],
        _ratio(long_seq, "window_length=None", "window_length=100"),
        _ratio(long_seq, "window_length=None", "window_length=100", "cpu_median"),
        note=f"{speed['window_length=None'] / 1e3:.2f}k vs "
             f"{speed['window_length=100'] / 1e3:.2f}k steps/s"))

    for a, b in (("W1 fit, n_threads=2", "W1 fit, n_threads=1"),
                 ("W2 fit, n_threads=2", "W2 fit, n_threads=1"),
                 *[(k, k.replace("n_threads=2", "n_threads=1"))
                   for k in threads if k.startswith("predict") and k.endswith("=2")],
                 ("W2 fit, dtype=float64", "W2 fit, dtype=float32")):
        rows.append(_row("threads and dtype", f"{a} / {b.split(', ')[-1]}",
                         threads[a]["wall_median"], b, threads[b]["wall_median"],
                         _ratio(threads, a, b), _ratio(threads, a, b, "cpu_median")))

    rows.append(_row(
        "GridSearchCV on W1", "n_jobs=2 / n_jobs=1", grid["n_jobs=2"]["wall_median"],
        "n_jobs=1", grid["n_jobs=1"]["wall_median"], _ratio(grid, "n_jobs=2", "n_jobs=1"),
        note=f"{grid_info['n_candidates x folds']} fits, {grid_info['backend']} backend; "
             f"first n_jobs=2 call {grid_info['first n_jobs=2 call, wall s']:.2f} s "
             "(with worker start-up)"))
    target("GridSearchCV W1: n_jobs=2 / n_jobs=1", _ratio(grid, "n_jobs=2", "n_jobs=1"), 1.0)

    by_size = {(m["kind"], m["n_sequences"], m["length"]): m for m in memory}
    for kind in ("predict", "sample"):
        runs = sorted((k for k in by_size if k[0] == kind), key=lambda k: (k[1], k[2]))
        if len(runs) < 2:
            continue
        longest = max(runs, key=lambda k: (k[1], k[2]))
        shorter = [k for k in runs if k[1] == longest[1] and k[2] < longest[2]]
        if shorter:
            short = max(shorter, key=lambda k: k[2])
            grow = by_size[longest]["working_bytes"]
            base_bytes = by_size[short]["working_bytes"]
            # Bounded: ten times the frames may not need more than 1.5x the
            # working memory, plus 8 MiB of allocator slack.
            limit = 1.5 * base_bytes + 8 * 2**20
            target(f"{kind}: working memory at {longest[2]} frames, "
                   f"MiB (limit 1.5 x {short[2]} frames + 8 MiB)",
                   grow / 2**20, limit / 2**20)
    return rows, targets


def _fmt(value, unit):
    if value is None:
        return ""
    if unit == "us":
        return f"{value:.1f} us"
    if value >= 1:
        return f"{value:.2f} s"
    return f"{value * 1e3:.1f} ms"


def markdown(result):
    """The table, with the machine, versions and thread settings above it."""
    env = result["environment"]
    lines = [
        f"# skgru benchmarks ({result['mode']})",
        "",
        f"- machine: {env['cpu']}, {env['logical_cpus']} logical CPUs, {env['platform']}",
        (f"- load average at start / end: {env['load_average_at_start']} / "
         f"{env.get('load_average_at_end')}"),
        "- versions: " + ", ".join(f"{k} {v}" for k, v in env["versions"].items()),
        (f"- threads: torch intra-op {env['torch_threads']}, inter-op "
         f"{env['torch_interop_threads']}; environment {env['thread_env']}; skgru "
         "n_threads=1 unless a row says otherwise"),
        (f"- medians of {result['sizes']['repeats']} interleaved runs, wall clock; "
         "the CPU ratio uses the process's CPU time instead"),
        f"- total time {result['elapsed_s']:.0f} s",
        "",
        "| section | measurement | value | baseline | baseline value | ratio | CPU ratio | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        cpu = f"{r['cpu_ratio']:.2f}" if r["cpu_ratio"] is not None else ""
        lines.append(
            f"| {r['section']} | {r['measurement']} | {_fmt(r['value'], r['unit'])} | "
            f"{r['baseline']} | {_fmt(r['baseline_value'], r['unit'])} | "
            f"{r['ratio']:.2f} | {cpu} | {r['note']} |")
    lines += ["", "## Targets", "", "| target | value | limit | met |", "|---|---|---|---|"]
    for t in result["targets"]:
        sign = "<=" if t["better"] == "lower" else ">="
        lines.append(f"| {t['target']} | {t['value']:.3g} | {sign} {t['limit']:.3g} | "
                     f"{'met' if t['met'] else 'missed'} |")
    where = ("measured in the benchmark's own process (quick mode: not a measurement)"
             if result["sizes"]["memory_in_process"] else "a fresh process per row")
    lines += ["", f"## Peak memory ({where})", "",
              ("| call | sequences x frames | input MiB | output MiB | peak above start MiB "
               "| working MiB (peak - output) | whole-sequence states MiB |"),
              "|---|---|---|---|---|---|---|"]
    mib = 2**20
    for m in result["memory"]:
        lines.append(
            f"| {m['kind']} | {m['n_sequences']} x {m['length']} | "
            f"{m['input_bytes'] / mib:.1f} | {m['output_bytes'] / mib:.1f} | "
            f"{m['peak_above_start_bytes'] / mib:.1f} | {m['working_bytes'] / mib:.1f} | "
            f"{m['whole_sequence_states_bytes'] / mib:.1f} |")
    info = result["grid_search"]
    lines += ["", (f"- torch threads in a fresh joblib worker: "
                   f"{info['torch threads in a fresh joblib worker']}; skgru sets n_threads "
                   "(default 1) inside fit, predict and sample and restores it afterwards.")]
    return "\n".join(lines) + "\n"


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def run(quick=False, out=DEFAULT_OUT, repeats=None):
    """Run every benchmark; write and return the results."""
    sizes = work.QUICK if quick else work.FULL
    if repeats is not None:
        sizes = work.Sizes(**{**asdict(sizes), "repeats": repeats})
    previous_threads = torch.get_num_threads()
    # One thread, as skgru's default: for these model sizes more threads only
    # add synchronisation, and the baselines run under the same setting.
    torch.set_num_threads(1)
    started = time.perf_counter()
    try:
        env = environment()
        section_seconds = {}

        def section(name, bench):
            t0 = time.perf_counter()
            value = bench(sizes)
            section_seconds[name] = time.perf_counter() - t0
            return value

        fit, fit_steps = section("fit", bench_fit)
        sample, peak, n_steps = section("sample", bench_sample)
        long_seq, long_steps = section("long_sequence", bench_long_sequence)
        threads = section("threads_and_dtype", bench_threads_and_dtype)
        grid, grid_info = section("grid_search", bench_grid_search)
        memory = section("memory", bench_memory)
    finally:
        torch.set_num_threads(previous_threads)
    rows, targets = summarise(fit, fit_steps, sample, peak, n_steps, long_seq, long_steps,
                              threads, grid, grid_info, memory, sizes.hidden_w2)
    env["load_average_at_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    result = _jsonable({
        "mode": "quick" if quick else "full",
        "environment": env,
        "sizes": asdict(sizes),
        "elapsed_s": time.perf_counter() - started,
        "section_seconds": section_seconds,
        "timings": {"fit": fit, "sample": sample, "long_sequence": long_seq,
                    "threads_and_dtype": threads, "grid_search": grid},
        "steps": {"fit": fit_steps, "long_sequence": long_steps, "sample_n_steps": n_steps},
        "gemm_peak_flops": peak,
        "grid_search": grid_info,
        "memory": memory,
        "rows": rows,
        "targets": targets,
    })
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmarks.json").write_text(json.dumps(result, indent=2))
    table = markdown(result)
    (out / "benchmarks.md").write_text(table)
    return result, table


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.run", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="tiny sizes: checks that everything runs, measures nothing")
    parser.add_argument("--out", default=str(DEFAULT_OUT),
                        help="folder for benchmarks.json and benchmarks.md")
    parser.add_argument("--repeats", type=int, default=None,
                        help="interleaved rounds per comparison (default 7, quick 1)")
    args = parser.parse_args(argv)
    _, table = run(quick=args.quick, out=args.out, repeats=args.repeats)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
