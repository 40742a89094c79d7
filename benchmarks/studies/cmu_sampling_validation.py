"""Sampling at noise_scale=1 cross-checked on the CMU benchmark's training takes alone.

Usage::

    python -m benchmarks.studies.cmu_sampling_validation [--data PATH]
        [--models recipe|single] [--params JSON ...] [--member-params JSON]
        [--held-out K ...] [--seeds N] [--samples N] [--frames N] [--jobs N]
        [--quick] [--out DIR]

For each parameter set of ``--params`` (what changes in the networks of the
model that ``--models`` names, as in :mod:`benchmarks.studies.cmu_generation`;
``{}`` is the model as it is), each of walking and running, each held-out
take (``--held-out``: positions among the action's training takes, by
default 1 and 2) and each seed, the model is trained on the action's other
training takes and samples ``--samples`` sequences of ``--frames`` frames at
``noise_scale=1`` from the held-out take's frames 1-50 (after the release's
first-frame artifact). Measured as :mod:`benchmarks.studies.cmu_generation`
measures its long samples: the samples with a value beyond 10 (blow-ups),
those beyond 10 in a channel that the fitted takes keep within 10 (beyond
the data), the largest value, and each sample's median std ratio from frame
300 on against the action's training takes. The test takes are never read:
this is where a change to sampling is chosen, :mod:`~benchmarks.studies.cmu_generation`
where it is checked. ``--member-params`` replaces the recipe's
``member_params``. It writes ``DIR/cmu_sampling_validation.md`` and ``.json``.
"""

import argparse
import json
import warnings
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning

from skgru.datasets import cmu_to_model, load_cmu_motion_prediction

from .._output import publish
from . import _ensemble_options
from .cmu import DEFAULT_DATA, DEFAULT_OUT
from .cmu_generation import ACTIONS, MEASURED_FROM, MODELS, long_sample_measures, make_model

SEED_FRAMES = 50
HELD_OUT_TAKES = (1, 2)


def sample_fold(data, action, held_out, name, params, member_params, seed, config):
    """The long-sample measures of one model trained without the action's take ``held_out``."""
    takes = [cmu_to_model(data, take) for take in data.train[action]]
    held, fitted = takes[held_out], [t for i, t in enumerate(takes) if i != held_out]
    model = make_model(name, seed, config["quick"], params, member_params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(fitted)
    seeds = np.repeat(held[None, 1 : 1 + SEED_FRAMES], config["samples"], axis=0)
    long = model.sample(seeds, config["frames"], noise_scale=1.0, random_state=0)
    return {
        "action": action,
        "held_out": held_out,
        "seed": seed,
        **long_sample_measures(long, takes, fitted),
    }


def run(data_path, name, params_list, member_params, *, held_out, seeds, jobs, config):
    data = load_cmu_motion_prediction(data_path)
    jobs_list = [
        (params, action, k, seed)
        for params in params_list
        for action in ACTIONS
        for k in held_out
        if k < len(data.train[action])
        for seed in range(seeds)
    ]
    folds = Parallel(n_jobs=jobs)(
        delayed(sample_fold)(data, action, k, name, params, member_params, seed, config)
        for params, action, k, seed in jobs_list
    )
    results = {}
    for (params, *_), fold in zip(jobs_list, folds):
        results.setdefault(json.dumps(params, sort_keys=True), []).append(fold)
    return {"model": name, "member_params": member_params, "results": results}


def markdown(result):
    lines = [
        f"Samples at noise_scale=1 from held-out training takes ({result['model']}"
        + (
            ""
            if result["member_params"] is None
            else f", member_params {json.dumps(result['member_params'])}"
        )
        + ")",
        "",
        "| parameters | action | blow-ups | beyond the data | largest | std ratio |",
        "|---|---|---|---|---|---|",
    ]
    for key, folds in result["results"].items():
        for action in ACTIONS:
            mine = [f for f in folds if f["action"] == action]
            if not mine:
                continue
            n = sum(f["n_samples"] for f in mine)
            ratios = [r for f in mine for r in f["std_ratio"]]
            lines.append(
                f"| `{key}` | {action} | {sum(f['blow_ups'] for f in mine)} of {n} | "
                f"{sum(f['beyond_data'] for f in mine)} of {n} | "
                f"{max(f['largest'] for f in mine):.1f} | "
                f"{min(ratios):.2f}-{max(ratios):.2f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.studies.cmu_sampling_validation",
        description=__doc__.split("\n")[0],
    )
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--models", choices=MODELS, default="recipe")
    parser.add_argument("--params", type=json.loads, nargs="*", default=[{}])
    _ensemble_options.add_member_params(parser, ensemble="the recipe")
    parser.add_argument("--held-out", type=int, nargs="*", default=list(HELD_OUT_TAKES))
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--samples", type=int, default=3)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="tiny networks: checks the command")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    if args.frames <= MEASURED_FROM + 1:
        parser.error(f"--frames must be above {MEASURED_FROM + 1}: std ratios start there")
    if any(k < 0 for k in args.held_out):
        parser.error("--held-out counts the action's training takes from 0")
    if not all(isinstance(p, dict) for p in args.params):
        parser.error("--params must be JSON objects")
    _ensemble_options.check(parser, args)
    config = {"quick": args.quick, "samples": args.samples, "frames": args.frames}
    result = run(
        args.data,
        args.models,
        args.params,
        args.member_params,
        held_out=tuple(args.held_out),
        seeds=args.seeds,
        jobs=args.jobs,
        config=config,
    )
    return publish(args.out, "cmu_sampling_validation", result, markdown(result))


if __name__ == "__main__":
    raise SystemExit(main())
