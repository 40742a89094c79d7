"""The estimators' defaults on every task they are meant for, against simple baselines.

Usage::

    python -m benchmarks.studies.defaults [--mocap PATH] [--seeds N] [--quick] [--out DIR]

Fits ``GRUSequenceRegressor()`` with every parameter at its default (only
``random_state`` set, once per seed) and writes ``DIR/defaults.md`` and
``DIR/defaults.json``:

* the motion protocol of the benchmark protocol (the used-by pipeline
  ``Pipeline([MocapNormalizer(), GRUSequenceRegressor()])`` on the MIT walking
  data): next-step MSE, the rollout at every horizon 1..25 against zero
  velocity, and 1,000 generated frames (median std ratio, gait period,
  blow-up), against zero velocity and the ridge AR that the validation tail
  chooses;
* the same pipeline on the MIT data resampled to 15, 60 and 120 fps (each
  channel interpolated linearly) and trained on the first 300 frames of the
  training part only: next-step MSE on the test part against zero velocity and
  a ridge AR chosen on the last 60 of those 300 frames (its next-step error);
* the memory task with ``hidden_size=7``: held-out R^2 and the fit's wall
  time with one torch thread; and its held-out R^2 on the draws
  ``make_memory_task(random_state=k)``, k = 0..4 (the model seeded with k),
  and on the same task with standard normal inputs instead of uniform ones;
* the CMU motion-prediction benchmark (``--cmu PATH``, by default the shared
  copy when it is there), one default model per action as in
  ``python -m benchmarks.studies.cmu``: the mean over the actions of the error
  relative to zero velocity at 80-400 ms and at 1000 ms, the worst action
  and frame, and the networks that kept their starting weights.

A change of default shows its effect on every task at once. Numbers are the
mean over seeds, with the spread (min to max).
"""

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from sklearn.pipeline import Pipeline

from skgru import GRUSequenceRegressor
from skgru.datasets import load_cmu_motion_prediction, load_mit_walking, make_memory_task
from skgru.forecasting import (
    PipelineForecaster,
    RidgeAR,
    ZeroVelocity,
    metrics,
    protocol_data,
    select_ridge_ar,
)
from skgru.preprocessing import MocapNormalizer

from .._output import publish
from . import cmu

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "results"
DEFAULT_MOCAP = Path(__file__).resolve().parents[3] / "shared" / "data" / "motion.mat"
FRAME_RATES = (15, 60, 120)
FIRST_FRAMES = 300
TARGETS = {
    "motion_next_step": 0.050,
    "motion_h25": 0.645,
    "std_ratio": (0.5, 1.5),
    "memory_r2": 0.99,
    "memory_seconds": 10.0,
    "ridge_ar_margin": 1.10,
    "cmu_short": cmu.TARGETS["defaults"]["short"],
    "cmu_long": cmu.TARGETS["defaults"]["long"],
}
MEMORY_DRAWS = range(5)


def _quiet_fit(estimator, X, y=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return estimator.fit(X, y)


def _default_pipeline(seed):
    return Pipeline(
        [("normalize", MocapNormalizer()), ("gru", GRUSequenceRegressor(random_state=seed))]
    )


def motion_protocol(data, seed, n_generate=1000):
    """The default pipeline on the protocol, with zero velocity's rollout for comparison."""
    start = time.perf_counter()
    pipeline = _quiet_fit(_default_pipeline(seed), data.raw_train)
    fit_seconds = time.perf_counter() - start
    forecaster = PipelineForecaster(pipeline, data.protocol)
    curve = metrics.rollout_mse(forecaster.rollout, data.test)
    zero = metrics.rollout_mse(ZeroVelocity().rollout, data.test)
    generated = forecaster.rollout(data.test[None, : metrics.CONTEXT], n_generate)[0]
    # The protocol's window (frames 300 to 1000), or the last half of a
    # shorter generation (--quick).
    window = (
        metrics.LONG_WINDOW
        if n_generate >= metrics.LONG_WINDOW[1]
        else (n_generate // 2, n_generate)
    )
    long = metrics.long_generation_stats(generated, data.real_std, data.gait_feature, window=window)
    return {
        "next_step": metrics.teacher_forced_mse(forecaster.next_step, data.test),
        "h25": float(curve[24]),
        "mean_1_25": float(curve.mean()),
        "horizons_behind_zero_velocity": [h + 1 for h in np.flatnonzero(curve >= zero)],
        "std_ratio": long["std_ratio_median"],
        "gait_period": long["gait_period"],
        "blow_up": long["blow_up"],
        "fit_seconds": fit_seconds,
    }


def motion_baselines(data):
    """Zero velocity and the validation-chosen ridge AR on the protocol."""
    (order, alpha), _ = select_ridge_ar(data.fit_part(), data.validation())
    ridge = RidgeAR(order, alpha).fit(data.train)
    out = {}
    for name, model in (("zero_velocity", ZeroVelocity()), (ridge.name, ridge)):
        curve = metrics.rollout_mse(model.rollout, data.test)
        out[name] = {
            "next_step": metrics.teacher_forced_mse(model.next_step, data.test),
            "h25": float(curve[24]),
            "mean_1_25": float(curve.mean()),
        }
    return out


def resample(frames, frame_rate, original=30.0):
    """Each channel interpolated linearly at ``frame_rate`` frames per second."""
    old = np.arange(frames.shape[0]) / original
    new = np.arange(0.0, old[-1] + 1e-9, 1.0 / frame_rate)
    return np.stack([np.interp(new, old, frames[:, j]) for j in range(frames.shape[1])], axis=1)


def few_frames_task(data, frame_rate, seeds, n_frames=FIRST_FRAMES):
    """The default pipeline on the first ``n_frames`` of the resampled training part."""
    first = resample(data.raw_train[0], frame_rate)[:n_frames]
    test = data.protocol.transform(resample(data.raw_test, frame_rate))
    context = int(round(metrics.CONTEXT * frame_rate / 30.0))
    train_z = data.protocol.transform(first)
    # Scored on the last 60 frames (the first 50 of the validation part are context).
    (order, alpha), _ = select_ridge_ar(
        [train_z[:-60]],
        train_z[-60 - metrics.CONTEXT :],
        criterion="next_step",
        orders=(1, 2, 3, 5),
        alphas=(1e-3, 0.01, 0.1, 1.0),
    )
    ridge = RidgeAR(order, alpha).fit([train_z])
    scores = []
    for seed in seeds:
        pipeline = _quiet_fit(_default_pipeline(seed), [first])
        forecaster = PipelineForecaster(pipeline, data.protocol)
        scores.append(metrics.teacher_forced_mse(forecaster.next_step, test, context=context))
    return {
        "gru": scores,
        "zero_velocity": metrics.teacher_forced_mse(
            ZeroVelocity().next_step, test, context=context
        ),
        "ridge_ar": metrics.teacher_forced_mse(ridge.next_step, test, context=context),
        "ridge_ar_name": ridge.name,
    }


def memory(seed):
    X, y = make_memory_task(random_state=seed)
    X_test, y_test = make_memory_task(random_state=seed + 1000)
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        start = time.perf_counter()
        model = _quiet_fit(GRUSequenceRegressor(hidden_size=7, random_state=seed), X, y)
        seconds = time.perf_counter() - start
    finally:
        torch.set_num_threads(previous)
    return {"r2": model.score(X_test, y_test), "seconds": seconds, "n_iter": model.n_iter_}


def memory_draw(k, inputs="uniform"):
    """The memory task's draw ``k`` (the model seeded with ``k``), held-out R^2 on a fresh draw.

    ``inputs="normal"`` replaces the uniform inputs by standard normal ones
    (the targets are the same sums of lagged inputs).
    """

    def draw(seed):
        X, y = make_memory_task(random_state=seed)
        if inputs == "normal":
            X = np.random.RandomState(seed).normal(size=X.shape)
            y = np.zeros_like(y)
            y[:, 3:, 0] += X[:, :-3, 0]
            y[:, 5:, 0] += X[:, :-5, 1]
        return X, y

    X, y = draw(k)
    X_test, y_test = draw(k + 1000)
    model = _quiet_fit(GRUSequenceRegressor(hidden_size=7, random_state=k), X, y)
    return model.score(X_test, y_test)


def cmu_rows(path, seeds, quick=False):
    """The defaults on the CMU benchmark, one model per action (``quick``: tiny networks)."""
    data = load_cmu_motion_prediction(path)
    ratios, facts = cmu.defaults_per_action(data, seeds, quick=quick)
    short = [data.report_ms.index(ms) for ms in cmu.SHORT_MS]
    frames = np.asarray(data.report_frames) - 1
    mean = np.mean(list(ratios.values()), axis=0)[frames]
    worst_action = max(ratios, key=lambda a: ratios[a].max())
    worst = ratios[worst_action]
    task = "CMU benchmark, one model per action"
    return [
        dict(
            task=task,
            measure="mean ratio to zero velocity, 80-400 ms",
            gru=f"{mean[short].mean():.3f}",
            zero_velocity="1",
            ridge_ar="",
            target=f"<= {TARGETS['cmu_short']}",
            met=mean[short].mean() <= TARGETS["cmu_short"],
        ),
        dict(
            task=task,
            measure="mean ratio to zero velocity, 1000 ms",
            gru=f"{mean[-1]:.3f}",
            zero_velocity="1",
            ridge_ar="",
            target=f"<= {TARGETS['cmu_long']}",
            met=mean[-1] <= TARGETS["cmu_long"],
        ),
        dict(
            task=task,
            measure="worst ratio, any action and frame (mean over seeds)",
            gru=f"{worst.max():.3f} ({worst_action}, frame {int(worst.argmax()) + 1})",
            zero_velocity="1",
            ridge_ar="",
            target="<= 1",
            met=worst.max() <= 1.0,
        ),
        dict(
            task=task,
            measure="networks that kept their starting weights",
            gru=f"{facts['kept_start']} of {facts['networks']}",
            zero_velocity="",
            ridge_ar="",
            target="0",
            met=facts["kept_start"] == 0,
        ),
    ], {a: r.tolist() for a, r in ratios.items()}


def _spread(values):
    values = np.asarray(values, dtype=float)
    return f"{values.mean():.4g} ({values.min():.4g}-{values.max():.4g})"


def markdown(results):
    lines = [
        "# skgru's defaults against simple baselines",
        "",
        f"Seeds: {results['seeds']}. Mean over seeds (min-max).",
        "",
        "| task | measure | default GRU | zero velocity | ridge AR | target | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in results["rows"]:
        lines.append(
            "| "
            + " | ".join(
                str(row[k])
                for k in ("task", "measure", "gru", "zero_velocity", "ridge_ar", "target", "met")
            )
            + " |"
        )
    return "\n".join(lines) + "\n"


def _motion_rows(runs, baselines):
    ridge_name = next(k for k in baselines if k != "zero_velocity")
    zero, ridge = baselines["zero_velocity"], baselines[ridge_name]
    col = lambda key: [r[key] for r in runs]  # noqa: E731
    behind = sorted({h for r in runs for h in r["horizons_behind_zero_velocity"]})
    low, high = TARGETS["std_ratio"]
    ratios = col("std_ratio")
    return [
        dict(
            task="motion protocol",
            measure="next-step MSE",
            gru=_spread(col("next_step")),
            zero_velocity=f"{zero['next_step']:.4g}",
            ridge_ar=f"{ridge['next_step']:.4g}",
            target=f"<= {TARGETS['motion_next_step']}",
            met=all(v <= TARGETS["motion_next_step"] for v in col("next_step")),
        ),
        dict(
            task="motion protocol",
            measure="rollout MSE h=25",
            gru=_spread(col("h25")),
            zero_velocity=f"{zero['h25']:.4g}",
            ridge_ar=f"{ridge['h25']:.4g}",
            target=f"<= {TARGETS['motion_h25']}",
            met=all(v <= TARGETS["motion_h25"] for v in col("h25")),
        ),
        dict(
            task="motion protocol",
            measure="horizons 1-25 not better than zero velocity",
            gru=behind or "none",
            zero_velocity="",
            ridge_ar="",
            target="none",
            met=not behind,
        ),
        dict(
            task="motion protocol",
            measure="1,000 frames: median std ratio",
            gru=_spread(ratios),
            zero_velocity="",
            ridge_ar="",
            target=f"in [{low}, {high}]",
            met=all(low <= v <= high for v in ratios) and not any(col("blow_up")),
        ),
        dict(
            task="motion protocol",
            measure="1,000 frames: gait period (real 33.5)",
            gru=_spread(col("gait_period")),
            zero_velocity="",
            ridge_ar="",
            target="",
            met="",
        ),
        dict(
            task="motion protocol",
            measure="fit seconds",
            gru=_spread(col("fit_seconds")),
            zero_velocity="",
            ridge_ar="",
            target="",
            met="",
        ),
    ]


def _few_frames_rows(few):
    rows = []
    for rate, r in few.items():
        worst = max(r["gru"])
        rows.append(
            dict(
                task=f"{rate} fps, first {FIRST_FRAMES} frames",
                measure="next-step MSE",
                gru=_spread(r["gru"]),
                zero_velocity=f"{r['zero_velocity']:.4g}",
                ridge_ar=f"{r['ridge_ar']:.4g} ({r['ridge_ar_name']})",
                target="< zero velocity, <= 1.1 x ridge AR",
                met=worst < r["zero_velocity"]
                and worst <= TARGETS["ridge_ar_margin"] * r["ridge_ar"],
            )
        )
    return rows


def _memory_rows(mem):
    return [
        dict(
            task="memory task, hidden_size=7",
            measure="held-out R^2",
            gru=_spread([m["r2"] for m in mem]),
            zero_velocity="",
            ridge_ar="",
            target=f">= {TARGETS['memory_r2']}",
            met=all(m["r2"] >= TARGETS["memory_r2"] for m in mem),
        ),
        dict(
            task="memory task, hidden_size=7",
            measure="fit seconds, one thread",
            gru=_spread([m["seconds"] for m in mem]),
            zero_velocity="",
            ridge_ar="",
            target=f"< {TARGETS['memory_seconds']}",
            met=all(m["seconds"] < TARGETS["memory_seconds"] for m in mem),
        ),
    ]


def _memory_draw_rows(draws):
    rows = []
    for inputs, scores in draws.items():
        rows.append(
            dict(
                task=f"memory task, {inputs} inputs, draws k=0..{len(scores) - 1}",
                measure="held-out R^2",
                gru=_spread(scores),
                zero_velocity="",
                ridge_ar="",
                target=f">= {TARGETS['memory_r2']}",
                met=all(r >= TARGETS["memory_r2"] for r in scores),
            )
        )
    return rows


def run(mocap, seeds, quick=False, cmu_path=None):
    results = {"seeds": list(seeds), "rows": []}
    mem = [memory(seed) for seed in seeds]
    results["memory"] = mem
    draws = MEMORY_DRAWS[:1] if quick else MEMORY_DRAWS
    # The seeds' own memory fits are the uniform draws of the same k.
    fitted = {seed: m["r2"] for seed, m in zip(seeds, mem)}
    results["memory_draws"] = {
        "uniform": [fitted[k] if k in fitted else memory_draw(k) for k in draws],
        "normal": [memory_draw(k, "normal") for k in draws],
    }
    if mocap is not None:
        data = protocol_data(load_mit_walking(mocap))
        runs = [motion_protocol(data, seed, n_generate=400 if quick else 1000) for seed in seeds]
        baselines = motion_baselines(data)
        rates = FRAME_RATES[:1] if quick else FRAME_RATES
        few = {rate: few_frames_task(data, rate, seeds) for rate in rates}
        results.update(motion=runs, motion_baselines=baselines, few_frames=few)
        results["rows"] += _motion_rows(runs, baselines) + _few_frames_rows(few)
    results["rows"] += _memory_rows(mem) + _memory_draw_rows(results["memory_draws"])
    if cmu_path is not None:
        rows, ratios = cmu_rows(cmu_path, seeds, quick=quick)
        results["cmu_ratios"] = ratios
        results["rows"] += rows
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.studies.defaults", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--mocap", type=Path, default=DEFAULT_MOCAP)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one seed, shorter generation")
    parser.add_argument(
        "--cmu",
        type=Path,
        default=cmu.DEFAULT_DATA,
        help="the CMU motion-prediction benchmark's folder",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    seeds = range(1 if args.quick else args.seeds)
    mocap = args.mocap if args.mocap.is_file() else None
    cmu_path = args.cmu if (args.cmu / "train").is_dir() else None
    results = run(mocap, seeds, quick=args.quick, cmu_path=cmu_path)
    return publish(args.out, "defaults", results, markdown(results))


if __name__ == "__main__":
    raise SystemExit(main())
