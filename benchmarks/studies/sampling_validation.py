"""Sampling at noise_scale=1 cross-checked on a held-out block of the MIT walk's training part.

Usage::

    python -m benchmarks.studies.sampling_validation [--mocap PATH] [--params JSON ...]
        [--seeds N] [--samples N] [--frames N] [--ensemble N] [--member-params JSON]
        [--draw moments|members ...] [--base recipe|defaults] [--noise-scale S]
        [--test-part] [--jobs N] [--quick] [--out DIR]

For each parameter set of ``--params`` (a JSON dict of what changes from the
motion recipe's network, :func:`skgru.recipes.motion_params`; ``{}`` is the
recipe's; with ``--base defaults``, from
``GRUSequenceRegressor(loss="gaussian")`` with its other parameters at their
defaults) and each model seed, one network is trained on the training part
without the block of frames 1,952-2,502 of its long recording (the last fold
of :mod:`benchmarks.studies.defaults_validation`) and scored on that block:
the next-step error, the error 25 frames ahead, and ``--samples`` samples of
``--frames`` frames at ``noise_scale=1`` from the block's first 50 frames,
measured from frame 300 on (median std ratio and gait against the training
part, and the frames with a value beyond 10 standard deviations), and the
share of the block's real values 25 frames ahead of every 25th frame inside
the central 95% of 100 samples (the coverage, as the reproduction measures
it on the test part). The
training part itself has values beyond 10 in a few channels (the collar and
wrists), so the samples' frames beyond 10 are also counted in the channels
that the training part keeps within 10 ("beyond the data"), and each sample's
largest value is given relative to its channel's largest in the training
part. Nothing of the test part is scored (but see ``--test-part``). With ``--ensemble N``, the model
is the recipe's :class:`~skgru.SeedEnsembleRegressor` of N networks with those
parameters (its members alternating as the recipe's, or as
``--member-params`` says: ``'[{}]'`` trains them all alike), the seed being
the ensemble's, and its samples are drawn in each way that ``--draw`` names
(the ``draw`` of its ``sample``). It writes ``DIR/sampling_validation.md`` and ``.json``.

``--noise-scale S`` draws every sample (the long ones and those of the
coverage) at ``noise_scale=S`` instead of 1: how much wider than the model's
own distribution the samples must be drawn to cover the real motion, and
what that costs in excursions.

``--test-part`` is the final check of a choice made on the block, never a
way to choose: the models are trained on the whole training part and scored
on the test part, their samples starting from its first 50 frames (the
reproduction's test seed). It writes ``DIR/sampling_test.md`` and ``.json``.
"""

import json

import numpy as np
from joblib import Parallel, delayed

from skgru._commands._options import correlation_or_fitted
from skgru.datasets import load_mit_walking
from skgru.forecasting import PipelineForecaster, metrics, protocol_data
from skgru.recipes import make_motion_pipeline, motion_params
from skgru.reproduce.generation_measures import coverage_ahead

from .._output import publish
from . import _ensemble_options, _mit_study
from .defaults_validation import BLOCKS, fit_pipeline, fit_timed, folds

#: The held-out block: the last fold of the defaults' cross-validation.
BLOCK = BLOCKS[-1]
#: Generated frames before this are not measured: the seed's pull has worn off.
MEASURED_FROM = 300
#: The samples' coverage is the reproduction's measure (``coverage_ahead``),
#: from every this many frames of the block.
COVERAGE_STRIDE = 25
#: What ``--params`` changes: the recipe's network, or GRUSequenceRegressor's
#: defaults with a Gaussian output (a single default network).
BASES = {"recipe": motion_params, "defaults": lambda: {"loss": "gaussian"}}


def fit_model(train, params, seed, ensemble=1, member_params=None):
    """One network (``ensemble=1``) or the recipe's ensemble, fitted on ``train``.

    Returns the pipeline and the seconds its fit took.
    """
    if ensemble == 1:
        return fit_pipeline(train, params, seed)
    pipeline = make_motion_pipeline(n_estimators=ensemble, random_state=seed, **params)
    if member_params is not None:
        pipeline.set_params(regressor__member_params=member_params)
    return fit_timed(pipeline, train)


def sample_coverage_ahead(forecaster, block, noise_scale=1.0, **sample_params):
    """Share of the block's real values 25 frames ahead inside the samples' central 95%."""

    def sample(seeds, n_steps, noise_scale, random_state):
        return forecaster.rollout(
            seeds, n_steps, noise_scale=noise_scale, random_state=random_state, **sample_params
        )

    return coverage_ahead(sample, block, metrics.CONTEXT, noise_scale, 0, COVERAGE_STRIDE)


def score_seed(
    train,
    block,
    data,
    params,
    seed,
    n_samples,
    n_frames,
    ensemble=1,
    member_params=None,
    draws=("moments",),
    noise_scale=1.0,
    correlations=(0.0,),
):
    """One model's errors on ``block`` and the measures of its samples, per way of drawing."""
    pipeline, seconds = fit_model(train, params, seed, ensemble, member_params)
    forecaster = PipelineForecaster(pipeline, data.protocol)
    real_std = np.concatenate(data.train).std(axis=0)
    moving = real_std > 1e-6
    gait = int(moving[: data.gait_feature].sum())
    # Each channel's largest magnitude in the frames the network was fitted on.
    train_max = np.abs(data.protocol.transform(np.concatenate(train))).max(axis=0)[moving]
    # A single network samples in one way: its own distribution.
    draw_params = {
        way_name(d, c): {
            **({"draw": d} if ensemble > 1 else {}),
            **({"noise_correlation": c} if c != 0 else {}),
        }
        for d in draws
        for c in correlations
    }
    samples, coverage = {}, {}
    for draw, sample_params in draw_params.items():
        coverage[draw] = sample_coverage_ahead(forecaster, block, noise_scale, **sample_params)
        samples[draw] = []
        for random_state in range(n_samples):
            frames = forecaster.rollout(
                block[None, :50],
                n_frames,
                noise_scale=noise_scale,
                random_state=random_state,
                **sample_params,
            )[0][:, moving]
            stats = metrics.long_generation_stats(
                frames, real_std[moving], gait, window=(MEASURED_FROM, n_frames)
            )
            beyond = np.abs(frames) > metrics.BLOW_UP
            stats["frames_beyond"] = int(beyond.any(axis=1).sum())
            stats["frames_beyond_data"] = int(
                beyond[:, train_max <= metrics.BLOW_UP].any(axis=1).sum()
            )
            stats["range_ratio"] = float((np.abs(frames) / train_max).max())
            samples[draw].append(stats)
    return {
        "seed": seed,
        "residual_autocorrelation": _autocorrelation(pipeline[-1]),
        "next_step": metrics.teacher_forced_mse(forecaster.next_step, block),
        "h25": float(metrics.rollout_mse(forecaster.rollout, block)[-1]),
        "fit_seconds": seconds,
        "samples": samples,
        "coverage_95": coverage,
    }


def _autocorrelation(model):
    """Median and range over the outputs of what ``noise_correlation="fitted"`` draws with."""
    members = getattr(model, "estimators_", [model])
    rho = np.mean([m.residual_autocorrelation_ for m in members], axis=0)
    return {"median": float(np.median(rho)), "min": float(rho.min()), "max": float(rho.max())}


def way_name(draw, correlation):
    """The key of one way of drawing: the ensemble's ``draw``, and the correlation if any."""
    return draw if correlation == 0 else f"{draw}, noise_correlation={correlation}"


def summarise(fits, draw="moments"):
    """Ranges over the fits and their samples (drawn as ``draw``) of one parameter set."""
    samples = [s for fit in fits for s in fit["samples"][draw]]
    gaits = [s["gait_period"] for s in samples if np.isfinite(s["gait_period"])]

    def span(values):
        return [float(np.min(values)), float(np.max(values))] if len(values) else None

    return {
        "next_step": span([f["next_step"] for f in fits]),
        "h25": span([f["h25"] for f in fits]),
        "std_ratio": span([s["std_ratio_median"] for s in samples]),
        "gait": span(gaits),
        "samples_beyond": sum(s["frames_beyond"] > 0 for s in samples),
        "n_samples": len(samples),
        "frames_beyond": sum(s["frames_beyond"] for s in samples),
        "largest": float(max(s["max_abs"] for s in samples)),
        "samples_beyond_data": sum(s["frames_beyond_data"] > 0 for s in samples),
        "frames_beyond_data": sum(s["frames_beyond_data"] for s in samples),
        "range_ratio": span([s["range_ratio"] for s in samples]),
        "coverage_95": span([f["coverage_95"][draw] for f in fits]),
    }


def run(
    mocap,
    param_sets,
    seeds,
    *,
    n_samples=5,
    n_frames=2000,
    ensemble=1,
    member_params=None,
    draws=("moments",),
    base="recipe",
    noise_scale=1.0,
    correlations=(0.0,),
    test_part=False,
    quick=False,
    n_jobs=2,
):
    data = protocol_data(load_mit_walking(mocap))
    if test_part:
        train, block = list(data.raw_train), data.test
    else:
        ((train, block),) = folds(data, (BLOCK,))
    base_params = BASES[base]()
    if quick:
        base_params.update(hidden_size=4, max_iter=2)
    jobs = [(json.dumps(p, sort_keys=True), seed) for p in param_sets for seed in seeds]
    fits = Parallel(n_jobs=n_jobs)(
        delayed(score_seed)(
            train,
            block,
            data,
            {**base_params, **json.loads(key)},
            seed,
            n_samples,
            n_frames,
            ensemble,
            member_params,
            tuple(draws),
            noise_scale,
            tuple(correlations),
        )
        for key, seed in jobs
    )
    by_params = {}
    for (key, _), fit in zip(jobs, fits):
        by_params.setdefault(key, []).append(fit)
    return {
        "block": None if test_part else list(BLOCK),
        "part": "test" if test_part else "block",
        "base": base,
        "noise_scale": noise_scale,
        "seeds": list(seeds),
        "n_frames": n_frames,
        "ensemble": ensemble,
        "member_params": member_params,
        "candidates": [
            {
                "params": json.loads(key),
                "draw": way_name(draw, correlation),
                "summary": summarise(f, way_name(draw, correlation)),
                "fits": f,
            }
            for key, f in by_params.items()
            for draw in draws
            for correlation in correlations
        ],
    }


def _span(values, digits):
    if values is None:
        return "-"
    low, high = (f"{v:.{digits}f}" for v in values)
    return low if low == high else f"{low}-{high}"


def markdown(results):
    scale = f"noise_scale={results.get('noise_scale', 1.0):g}"
    if results.get("part") == "test":
        title = f"# Sampling at {scale} from the test part, trained on the training part"
    else:
        start, stop = results["block"]
        title = f"# Sampling at {scale}, block {start}-{stop} of the training part held out"
    lines = [
        title,
        "",
        f"Seeds {results['seeds']}; {results['n_frames']} frames per sample, measured from "
        f"frame {MEASURED_FROM}; parameters changed from "
        + (
            '`GRUSequenceRegressor(loss="gaussian")`\'s defaults.'
            if results.get("base") == "defaults"
            else "the motion recipe's network."
        ),
    ]
    ensemble = results.get("ensemble", 1)
    if ensemble > 1:
        members = results.get("member_params")
        lines.append(
            f"Each model is an ensemble of {ensemble} such networks, their members "
            + ("as the recipe's." if members is None else f"varied by {json.dumps(members)}.")
        )
    lines += [
        "",
        "| parameters | draw | next step | 25 frames | std ratio | gait | samples beyond 10 | "
        "frames beyond 10 | largest | samples beyond the data | frames beyond the data | "
        "largest / training range | coverage 25 frames ahead |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for candidate in results["candidates"]:
        s = candidate["summary"]
        draw = candidate["draw"] if ensemble > 1 else candidate["draw"].replace("moments", "own")
        lines.append(
            f"| `{json.dumps(candidate['params'])}` | {draw} | {_span(s['next_step'], 4)} | "
            f"{_span(s['h25'], 3)} | {_span(s['std_ratio'], 2)} | {_span(s['gait'], 1)} | "
            f"{s['samples_beyond']} of {s['n_samples']} | {s['frames_beyond']} | "
            f"{s['largest']:.1f} | {s['samples_beyond_data']} of {s['n_samples']} | "
            f"{s['frames_beyond_data']} | {_span(s['range_ratio'], 2)} | "
            f"{_span(s['coverage_95'], 3)} |"
        )
    fitted = {
        json.dumps(c["params"]): c
        for c in results["candidates"]
        if "noise_correlation=fitted" in c["draw"]
    }
    for candidate in fitted.values():
        rho = [f["residual_autocorrelation"] for f in candidate["fits"]]
        lines += [
            "",
            f'`noise_correlation="fitted"` with `{json.dumps(candidate["params"])}` draws '
            "with each output's residual autocorrelation: median "
            f"{_span([min(r['median'] for r in rho), max(r['median'] for r in rho)], 2)} "
            f"over the fits, from {min(r['min'] for r in rho):.2f} to "
            f"{max(r['max'] for r in rho):.2f}.",
        ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = _mit_study.parser(
        "python -m benchmarks.studies.sampling_validation",
        __doc__.split("\n")[0],
        changed_from="the recipe's network",
        example='{"loss": "gaussian_mixture", "input_noise": 0.2}',
        seeds=3,
    )
    parser.add_argument("--samples", type=int, default=5)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument(
        "--ensemble", type=int, default=1, help="networks per model (default: 1, one network)"
    )
    parser.add_argument(
        "--base",
        choices=sorted(BASES),
        default="recipe",
        help="what --params change: the recipe's network (default), or "
        "GRUSequenceRegressor(loss='gaussian') with its other defaults",
    )
    parser.add_argument(
        "--test-part",
        action="store_true",
        help="train on the whole training part and score on the test part: the final "
        "check of a choice made on the block, not a way to choose",
    )
    parser.add_argument(
        "--noise-scale",
        type=float,
        default=1.0,
        help="the noise_scale of every sample (default: 1, the model's own distribution)",
    )
    parser.add_argument(
        "--noise-correlation",
        nargs="+",
        type=correlation_or_fitted,
        default=[0.0],
        help="the noise_correlation of the samples, a number in [-1, 1] or 'fitted'; "
        "several sample the same fits in each way (default: 0, independent draws)",
    )
    _ensemble_options.add_arguments(parser, ensemble="the ensemble", several_draws=True)
    args = _mit_study.parse(parser, argv)
    if not args.noise_scale > 0:
        parser.error("--noise-scale must be above 0: the study measures samples")
    if args.base == "defaults" and args.ensemble != 1:
        parser.error("--base defaults is one network: the ensembles are the recipe's")
    if args.frames <= MEASURED_FROM + 1:
        parser.error(f"--frames must be above {MEASURED_FROM + 1}: samples are measured from there")
    if args.ensemble < 1:
        parser.error("--ensemble must be at least 1")
    if args.ensemble == 1 and (args.member_params is not None or args.draw != ["moments"]):
        parser.error("--member-params and --draw apply to ensembles: give --ensemble 2 or more")
    _ensemble_options.check(parser, args)
    results = run(
        args.mocap,
        args.params,
        range(args.seeds),
        n_samples=args.samples,
        n_frames=args.frames,
        ensemble=args.ensemble,
        member_params=args.member_params,
        draws=list(dict.fromkeys(args.draw)),
        base=args.base,
        noise_scale=args.noise_scale,
        correlations=list(dict.fromkeys(args.noise_correlation)),
        test_part=args.test_part,
        quick=args.quick,
        n_jobs=args.jobs,
    )
    name = "sampling_test" if args.test_part else "sampling_validation"
    return publish(args.out, name, results, markdown(results))


if __name__ == "__main__":
    raise SystemExit(main())
