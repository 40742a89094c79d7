"""Sampling at noise_scale=1 cross-checked on a held-out block of the MIT walk's training part.

Usage::

    python -m benchmarks.studies.sampling_validation [--mocap PATH] [--params JSON ...]
        [--seeds N] [--samples N] [--frames N] [--jobs N] [--quick] [--out DIR]

For each parameter set of ``--params`` (a JSON dict of what changes from the
motion recipe's network, :func:`skgru.recipes.motion_params`; ``{}`` is the
recipe's) and each model seed, one network is trained on the training part
without the block of frames 1,952-2,502 of its long recording (the last fold
of :mod:`benchmarks.studies.defaults_validation`) and scored on that block:
the next-step error, the error 25 frames ahead, and ``--samples`` samples of
``--frames`` frames at ``noise_scale=1`` from the block's first 50 frames,
measured from frame 300 on (median std ratio and gait against the training
part, and the frames with a value beyond 10 standard deviations). The
training part itself has values beyond 10 in a few channels (the collar and
wrists), so the samples' frames beyond 10 are also counted in the channels
that the training part keeps within 10 ("beyond the data"), and each sample's
largest value is given relative to its channel's largest in the training
part. Nothing of the test part is scored. It writes ``DIR/sampling_validation.md`` and ``.json``.
"""

import json

import numpy as np
from joblib import Parallel, delayed

from skgru.datasets import load_mit_walking
from skgru.forecasting import PipelineForecaster, metrics, protocol_data
from skgru.recipes import motion_params

from .._output import publish
from . import _mit_study
from .defaults_validation import BLOCKS, fit_pipeline, folds

#: The held-out block: the last fold of the defaults' cross-validation.
BLOCK = BLOCKS[-1]
#: Generated frames before this are not measured: the seed's pull has worn off.
MEASURED_FROM = 300


def score_seed(train, block, data, params, seed, n_samples, n_frames):
    """One network's errors on ``block`` and the measures of its samples."""
    pipeline, seconds = fit_pipeline(train, params, seed)
    forecaster = PipelineForecaster(pipeline, data.protocol)
    real_std = np.concatenate(data.train).std(axis=0)
    moving = real_std > 1e-6
    gait = int(moving[: data.gait_feature].sum())
    # Each channel's largest magnitude in the frames the network was fitted on.
    train_max = np.abs(data.protocol.transform(np.concatenate(train))).max(axis=0)[moving]
    samples = []
    for random_state in range(n_samples):
        frames = forecaster.rollout(
            block[None, :50], n_frames, noise_scale=1.0, random_state=random_state
        )[0][:, moving]
        stats = metrics.long_generation_stats(
            frames, real_std[moving], gait, window=(MEASURED_FROM, n_frames)
        )
        beyond = np.abs(frames) > metrics.BLOW_UP
        stats["frames_beyond"] = int(beyond.any(axis=1).sum())
        stats["frames_beyond_data"] = int(beyond[:, train_max <= metrics.BLOW_UP].any(axis=1).sum())
        stats["range_ratio"] = float((np.abs(frames) / train_max).max())
        samples.append(stats)
    return {
        "seed": seed,
        "next_step": metrics.teacher_forced_mse(forecaster.next_step, block),
        "h25": float(metrics.rollout_mse(forecaster.rollout, block)[-1]),
        "fit_seconds": seconds,
        "samples": samples,
    }


def summarise(fits):
    """Ranges over the fits and their samples of one parameter set."""
    samples = [s for fit in fits for s in fit["samples"]]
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
    }


def run(mocap, param_sets, seeds, *, n_samples=5, n_frames=2000, quick=False, n_jobs=2):
    data = protocol_data(load_mit_walking(mocap))
    ((train, block),) = folds(data, (BLOCK,))
    base = motion_params()
    if quick:
        base.update(hidden_size=4, max_iter=2)
    jobs = [(json.dumps(p, sort_keys=True), seed) for p in param_sets for seed in seeds]
    fits = Parallel(n_jobs=n_jobs)(
        delayed(score_seed)(
            train, block, data, {**base, **json.loads(key)}, seed, n_samples, n_frames
        )
        for key, seed in jobs
    )
    by_params = {}
    for (key, _), fit in zip(jobs, fits):
        by_params.setdefault(key, []).append(fit)
    return {
        "block": list(BLOCK),
        "seeds": list(seeds),
        "n_frames": n_frames,
        "candidates": [
            {"params": json.loads(key), "summary": summarise(f), "fits": f}
            for key, f in by_params.items()
        ],
    }


def _span(values, digits):
    if values is None:
        return "-"
    low, high = (f"{v:.{digits}f}" for v in values)
    return low if low == high else f"{low}-{high}"


def markdown(results):
    start, stop = results["block"]
    lines = [
        f"# Sampling at noise_scale=1, block {start}-{stop} of the training part held out",
        "",
        f"Seeds {results['seeds']}; {results['n_frames']} frames per sample, measured from "
        f"frame {MEASURED_FROM}; parameters changed from the motion recipe's network.",
        "",
        "| parameters | next step | 25 frames | std ratio | gait | samples beyond 10 | "
        "frames beyond 10 | largest | samples beyond the data | frames beyond the data | "
        "largest / training range |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for candidate in results["candidates"]:
        s = candidate["summary"]
        lines.append(
            f"| `{json.dumps(candidate['params'])}` | {_span(s['next_step'], 4)} | "
            f"{_span(s['h25'], 3)} | {_span(s['std_ratio'], 2)} | {_span(s['gait'], 1)} | "
            f"{s['samples_beyond']} of {s['n_samples']} | {s['frames_beyond']} | "
            f"{s['largest']:.1f} | {s['samples_beyond_data']} of {s['n_samples']} | "
            f"{s['frames_beyond_data']} | {_span(s['range_ratio'], 2)} |"
        )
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
    args = _mit_study.parse(parser, argv)
    if args.frames <= MEASURED_FROM + 1:
        parser.error(f"--frames must be above {MEASURED_FROM + 1}: samples are measured from there")
    results = run(
        args.mocap,
        args.params,
        range(args.seeds),
        n_samples=args.samples,
        n_frames=args.frames,
        quick=args.quick,
        n_jobs=args.jobs,
    )
    return publish(args.out, "sampling_validation", results, markdown(results))


if __name__ == "__main__":
    raise SystemExit(main())
