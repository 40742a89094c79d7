"""Parameters cross-validated over the takes of the CMU benchmark's training files.

Usage::

    python -m benchmarks.studies.cmu_validation [--data PATH] [--params JSON ...]
        [--base {defaults,recipe}] [--setting {per action,all actions}]
        [--after-fit JSON ...] [--member-params JSON] [--held-out K ...]
        [--seeds N] [--jobs N] [--quick] [--out DIR]

For each parameter set of ``--params`` (a JSON dict of what changes from
``GRUSequenceRegressor()``'s defaults, or with ``--base recipe`` from the
network of the motion recipe, whose 6 networks are then fitted; ``{}`` is
the defaults or the recipe), each action and each held-out take
(``--held-out``: positions among the action's training takes, counted from
0; by default 1 and 2, its second and third takes), one model is trained on
the action's other training takes and
scored on 8 windows of the held-out take (50 seed frames, 25 to predict,
drawn as :func:`benchmarks.studies.cmu.validation_windows` draws them), by
the benchmark's Euler-angle error relative to zero velocity's. The figure of
a parameter set is the mean over actions and folds of that ratio, averaged
over 80-400 ms and at 1000 ms. The test windows are never read. The units
are the protocol's (its means, deviations and modelled columns, over all
the training files, the held-out take's included), as the benchmark fixes
them for every model. It writes ``DIR/cmu_validation.md`` and ``.json``.

With ``--setting "all actions"`` each fold trains one model on every
training file of the benchmark but the held-out take of each scored action,
and scores it on each of those takes, as the benchmark's second setting
trains. ``--after-fit`` gives parameters set on each fitted network before it
is scored (``error_model``, which changes the forecasts and not the fit):
each fit is then scored once for each, under the key ``PARAMS then AFTER``.
``--member-params`` replaces the recipe's ``member_params`` (a JSON list of
what each of its networks changes in turn, after ``--params``).
"""

import argparse
import dataclasses
import json
import time
import warnings
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor
from skgru.datasets import cmu_to_model, load_cmu_motion_prediction
from skgru.reproduce.motion_settings import MotionSettings

from .._output import publish
from . import _ensemble_options
from .cmu import (
    DEFAULT_DATA,
    DEFAULT_OUT,
    SHORT_MS,
    Forecaster,
    make_recipe,
    networks,
    validation_windows,
    window_measures,
    with_network_params,
    zero_velocity,
)

HELD_OUT_TAKES = (1, 2)
SETTINGS = ("per action", "all actions")


def make_model(params, seed, base="defaults", quick=False, member_params=None):
    """The defaults or the recipe, with ``params`` changed in (each of) its network(s).

    ``member_params``, if given, replaces the recipe's.
    """
    if base == "recipe":
        settings = MotionSettings.quick() if quick else MotionSettings()
        settings = with_network_params(settings, params)
        if member_params is not None:
            settings = dataclasses.replace(settings, member_params=tuple(member_params))
        return make_recipe(seed, settings)
    if member_params is not None:
        raise ValueError("member_params are the recipe's: use them with base='recipe'")
    model = GRUSequenceRegressor(random_state=seed, **params)
    if quick:
        model.set_params(hidden_size=8, max_iter=2)
    return model


def fold_takes(data, setting, action, held_out):
    """The raw takes a fold trains on, and the actions whose take ``held_out`` it scores."""
    if setting == "all actions":
        scored = [a for a in data.actions if held_out < len(data.train[a])]
        train = [
            take
            for a, takes in data.train.items()
            for k, take in enumerate(takes)
            if not (a in scored and k == held_out)
        ]
        return train, scored
    return [t for k, t in enumerate(data.train[action]) if k != held_out], [action]


def score_fold(
    data,
    action,
    held_out,
    params,
    seed,
    quick=False,
    base="defaults",
    *,
    setting="per action",
    after_fit=({},),
    member_params=None,
):
    """Ratios to zero velocity of one model trained without take ``held_out``.

    One entry per scored action and per dict of ``after_fit`` (set on each
    network after the fit, in turn), in that order.
    """
    train, scored = fold_takes(data, setting, action, held_out)
    model = make_model(params, seed, base, quick, member_params)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit([cmu_to_model(data, t) for t in train])
    seconds = time.perf_counter() - start
    # Each entry of after_fit changes the fitted networks as they were, not as
    # the entry before it left them.
    touched = {name for changes in after_fit for name in changes}
    fitted = [(n, {name: n.get_params()[name] for name in touched}) for n in networks(model)]
    # The windows and zero velocity's errors do not depend on the change.
    baselines = {}
    for a in scored:
        windows = validation_windows(data.train[a][held_out], data)
        baselines[a] = windows, window_measures(Forecaster(data, zero_velocity), windows, data)
    out = []
    for changes in after_fit:
        for network, as_fitted in fitted:
            network.set_params(**{**as_fitted, **changes})
        for a, (windows, zero) in baselines.items():
            errors = window_measures(Forecaster(data, model.sample), windows, data)
            out.append(
                {
                    "action": a,
                    "held_out": held_out,
                    "seed": seed,
                    "after_fit": dict(changes),
                    "ratio": (errors["errors"] / zero["errors"]).tolist(),
                    "rotation_ratio": (
                        errors["rotation_errors"] / zero["rotation_errors"]
                    ).tolist(),
                    "fit_seconds": seconds,
                    "best_epochs": [int(n.best_epoch_) for n in networks(model)],
                    "n_iter": [int(n.n_iter_) for n in networks(model)],
                }
            )
    return out


def summarise(data, folds):
    """The mean ratio over actions and folds at 80-400 ms and at 1000 ms, and per action.

    ``short`` and ``long`` are the protocol's Euler-angle error;
    ``rotation_short`` and ``rotation_long`` the rotation-angle error.
    """
    short = [data.report_frames[data.report_ms.index(ms)] - 1 for ms in SHORT_MS]
    long = data.report_frames[data.report_ms.index(1000)] - 1
    per_action = {}
    for fold in folds:
        entry = per_action.setdefault(fold["action"], {})
        for prefix, key in (("", "ratio"), ("rotation_", "rotation_ratio")):
            ratio = np.asarray(fold[key])
            entry.setdefault(f"{prefix}short", []).append(float(ratio[short].mean()))
            entry.setdefault(f"{prefix}long", []).append(float(ratio[long]))
    actions = {a: {k: float(np.mean(v)) for k, v in e.items()} for a, e in per_action.items()}
    means = {
        key: float(np.mean([a[key] for a in actions.values()]))
        for key in ("short", "long", "rotation_short", "rotation_long")
    }
    # A fit scored on several actions counts once.
    fits = list({(f["held_out"], f["seed"], f["fit_action"]): f for f in folds}.values())
    return {
        **means,
        "actions": actions,
        "kept_start": sum(epoch == 0 for f in fits for epoch in f["best_epochs"]),
        "networks": sum(len(f["best_epochs"]) for f in fits),
        "fits": len(fits),
        "fit_seconds": float(np.mean([f["fit_seconds"] for f in fits])),
    }


def _key(params, changes):
    key = json.dumps(params, sort_keys=True)
    return key if not changes else f"{key} then {json.dumps(changes, sort_keys=True)}"


def run(
    data_path,
    params_list,
    *,
    held_out=HELD_OUT_TAKES,
    seeds=1,
    jobs=2,
    quick=False,
    base="defaults",
    setting="per action",
    after_fit=({},),
    member_params=None,
):
    data = load_cmu_motion_prediction(data_path)
    # One scoring of each change: a repeated one would count its folds twice.
    after_fit = tuple({json.dumps(c, sort_keys=True): c for c in after_fit}.values())
    fitted_for = data.actions if setting == "per action" else ("all",)
    jobs_list = [
        (params, action, k, seed)
        for params in params_list
        for action in fitted_for
        for k in held_out
        if action == "all" or k < len(data.train[action])
        for seed in range(seeds)
    ]
    fits = Parallel(n_jobs=jobs)(
        delayed(score_fold)(
            data,
            action,
            k,
            params,
            seed,
            quick,
            base,
            setting=setting,
            after_fit=after_fit,
            member_params=member_params,
        )
        for params, action, k, seed in jobs_list
    )
    results = {}
    for (params, action, *_), entries in zip(jobs_list, fits):
        for entry in entries:
            entry["fit_action"] = action
            results.setdefault(_key(params, entry["after_fit"]), []).append(entry)
    out = {key: {"summary": summarise(data, f), "folds": f} for key, f in results.items()}
    if member_params is not None:
        out = {f"{key} with member_params {json.dumps(member_params)}": v for key, v in out.items()}
    return out


def markdown(result):
    actions = sorted(next(iter(result.values()))["summary"]["actions"])
    lines = [
        "Mean over actions and held-out takes of (error / zero velocity's error)",
        "",
        "| parameters | 80-400 ms | 1000 ms | " + " | ".join(actions) + " | rotation angles, "
        "80-400 ms | rotation angles, 1000 ms | kept start | fit s |",
        "|---|---|---|" + "---|" * len(actions) + "---|---|---|---|",
    ]
    for key, entry in result.items():
        s = entry["summary"]
        cells = " | ".join(f"{s['actions'][a]['short']:.3f}" for a in actions)
        lines.append(
            f"| `{key}` | {s['short']:.3f} | {s['long']:.3f} | {cells} | "
            f"{s['rotation_short']:.3f} | {s['rotation_long']:.3f} | "
            f"{s['kept_start']}/{s['networks']} | {s['fit_seconds']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--params", type=json.loads, nargs="*", default=[{}])
    parser.add_argument(
        "--base",
        choices=("defaults", "recipe"),
        default="defaults",
        help="what --params change: GRUSequenceRegressor()'s defaults, or the network of "
        "the motion recipe (6 networks per fit)",
    )
    parser.add_argument(
        "--setting",
        choices=SETTINGS,
        default="per action",
        help="one model per action, or one for every training file (each fold holding "
        "out that take of each scored action)",
    )
    parser.add_argument(
        "--after-fit",
        type=json.loads,
        nargs="*",
        default=[{}],
        help="parameters set on each fitted network before it is scored, in turn",
    )
    _ensemble_options.add_member_params(parser, ensemble="the recipe")
    parser.add_argument("--held-out", type=int, nargs="*", default=list(HELD_OUT_TAKES))
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="tiny fits, to check the script")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    _ensemble_options.check(parser, args)
    if args.member_params is not None and args.base != "recipe":
        parser.error("--member-params are the recipe's: give them with --base recipe")
    result = run(
        args.data,
        args.params,
        held_out=tuple(args.held_out),
        seeds=args.seeds,
        jobs=args.jobs,
        quick=args.quick,
        base=args.base,
        setting=args.setting,
        after_fit=tuple(args.after_fit),
        member_params=args.member_params,
    )
    return publish(args.out, "cmu_validation", result, markdown(result))


if __name__ == "__main__":
    raise SystemExit(main())
