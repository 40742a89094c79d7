"""The GRU recipe of ``skgru reproduce`` on the validation tail, where it was chosen.

Usage::

    python -m benchmarks.studies.recipe_validation [--mocap PATH] [--random-state N ...]
        [--member-params JSON] [--noise-scales S ...] [--draws N] [--quick] [--out DIR]

Fits the recipe (``MotionSettings()``: its ``recurrent_params``, the
``member_params`` its networks change in turn, and its number of networks) on
the fit part of the protocol's training data, the training part without its
last 500 frames, and scores it on those 500 frames, the validation tail. The
test part is never read. For each ``random_state`` it writes, to
``DIR/recipe_validation.md`` and ``.json``:

* the recipe and each of its networks: next-step MSE, the rollout errors at
  h = 1, 25 and their mean over 1..25, and 1,000 generated frames drawn with
  the recipe's ``generation_noise`` (median std ratio, gait period, blow-up);
* the recipe's long generation at each of ``--noise-scales``, ``--draws``
  draws each, which is how the generation noise is chosen (the largest with
  no blow-up);
* the next-frame log-likelihood of the recipe's Gaussian mixture against the
  ridge AR's Gaussian.

``--member-params '[]'`` makes every network the recipe's
``recurrent_params``; ``'[{"rollout_steps": 0}, {}]'`` alternates two kinds.
"""

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from skgru.datasets import load_mit_walking
from skgru.forecasting import PipelineForecaster, metrics, protocol_data, select_ridge_ar
from skgru.forecasting.mit_protocol import VALIDATION_FRAMES
from skgru.reproduce import likelihood
from skgru.reproduce.motion_models import fit_recipe
from skgru.reproduce.motion_settings import MotionSettings

from .._output import publish
from .defaults import DEFAULT_MOCAP, DEFAULT_OUT


def _scores(result):
    return {
        "label": result.label,
        "next_step": result.next_step_mse,
        "h1": result.rollout_mse["h1"],
        "h25": result.rollout_mse["h25"],
        "mean_1_25": result.rollout_mse["mean_1_25"],
        "std_ratio": result.long["std_ratio_median"],
        "gait_period": result.long["gait_period"],
        "blow_up": bool(result.long["blow_up"]),
    }


def _generation_draws(pipeline, data, settings, noise_scales, draws):
    forecaster = PipelineForecaster(pipeline, data.protocol)
    seed = data.test[None, : settings.seed_length]
    out = []
    for noise in noise_scales:
        for draw in range(draws):
            frames = forecaster.rollout(
                seed, settings.n_generate, noise_scale=noise, random_state=draw
            )[0]
            stats = metrics.long_generation_stats(
                frames, data.real_std, data.gait_feature, window=settings.long_window
            )
            out.append(
                {
                    "noise_scale": noise,
                    "draw": draw,
                    "std_ratio": stats["std_ratio_median"],
                    "gait_period": stats["gait_period"],
                    "blow_up": bool(stats["blow_up"]),
                }
            )
    return out


def run_one(split, settings, noise_scales, draws, n_jobs=2):
    """The recipe of ``settings`` fitted on ``split.train``, scored on ``split.test``."""
    start = time.perf_counter()
    result, _, _, pipeline, networks = fit_recipe(split, settings, n_jobs=n_jobs)
    fit_seconds = time.perf_counter() - start
    # The ridge AR of the likelihood's comparison, chosen one level down again.
    (order, alpha), _ = select_ridge_ar(
        split.fit_part(), split.validation(), orders=settings.ar_orders, alphas=settings.ar_alphas
    )
    scored = (
        likelihood.run(split, settings, {"order": order, "alpha": alpha}, pipeline, fit_seconds)
        if settings.recurrent_params.get("loss") == "gaussian"
        else None
    )
    return {
        "random_state": settings.random_state,
        "fit_seconds": fit_seconds,
        "recipe": _scores(result),
        "networks": [_scores(n) for n in networks] if len(networks) > 1 else [],
        "generation": _generation_draws(pipeline, split, settings, noise_scales, draws),
        "log_likelihood": None
        if scored is None
        else {
            key: {"per_frame": m.log_likelihood_per_frame, "coverage_95": m.coverage_95}
            for key, m in scored.models.items()
        },
    }


def _number(value, digits=3):
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def markdown(results):
    lines = [
        "# The GRU recipe on the validation tail",
        "",
        f"Fitted on the training part without its last {VALIDATION_FRAMES} frames, "
        f"scored on those (real gait period {_number(results['real_gait_period'], 1)} "
        f"frames). Member params: {results['member_params']}.",
        "",
    ]
    header = (
        "| model | next-step | h=1 | h=25 | mean h=1..25 | std ratio | gait | blow-up |\n"
        "|---|---|---|---|---|---|---|---|"
    )
    for run in results["runs"]:
        lines += [
            f"## random_state {run['random_state']} (fitted in {run['fit_seconds']:.0f} s)",
            "",
            header,
        ]
        for row in [run["recipe"], *run["networks"]]:
            lines.append(
                f"| {row['label']} | {_number(row['next_step'], 4)} | "
                f"{_number(row['h1'])} | {_number(row['h25'])} | "
                f"{_number(row['mean_1_25'])} | {_number(row['std_ratio'], 2)} | "
                f"{_number(row['gait_period'], 1)} | "
                f"{'yes' if row['blow_up'] else 'no'} |"
            )
        lines += [
            "",
            "| noise_scale | draw | std ratio | gait | blow-up |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {g['noise_scale']:g} | {g['draw']} | {_number(g['std_ratio'], 2)} | "
            f"{_number(g['gait_period'], 1)} | {'yes' if g['blow_up'] else 'no'} |"
            for g in run["generation"]
        ]
        if run["log_likelihood"]:
            lines += ["", "| model | log-likelihood per frame | 95% coverage |", "|---|---|---|"]
            lines += [
                f"| {key} | {_number(v['per_frame'], 2)} | {_number(v['coverage_95'])} |"
                for key, v in run["log_likelihood"].items()
            ]
        lines.append("")
    return "\n".join(lines)


def run(
    mocap,
    random_states,
    *,
    member_params=None,
    noise_scales=(0.25, 0.5),
    draws=2,
    quick=False,
    n_jobs=2,
):
    split = protocol_data(load_mit_walking(mocap)).validation_split()
    base = MotionSettings.quick() if quick else MotionSettings()
    if member_params is not None:
        base = replace(base, member_params=tuple(member_params))
    runs = [
        run_one(split, replace(base, random_state=rs), noise_scales, draws, n_jobs)
        for rs in random_states
    ]
    return {
        "member_params": [dict(p) for p in base.member_params],
        "real_gait_period": metrics.dominant_period(split.train[-1][:, split.gait_feature]),
        "runs": runs,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.studies.recipe_validation", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--mocap", type=Path, default=DEFAULT_MOCAP)
    parser.add_argument("--random-state", type=int, nargs="+", default=[0])
    parser.add_argument("--member-params", type=json.loads, default=None)
    parser.add_argument("--noise-scales", type=float, nargs="+", default=[0.25, 0.5])
    parser.add_argument("--draws", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="tiny networks, to check the command")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    if not args.mocap.is_file():
        parser.error(f"the MIT walking file is needed: {args.mocap} does not exist")
    results = run(
        args.mocap,
        args.random_state,
        member_params=args.member_params,
        noise_scales=args.noise_scales,
        draws=args.draws,
        quick=args.quick,
        n_jobs=args.jobs,
    )
    return publish(args.out, "recipe_validation", results, markdown(results))


if __name__ == "__main__":
    raise SystemExit(main())
