"""The defaults cross-validated over blocks of the MIT walk's training part.

Usage::

    python -m benchmarks.studies.defaults_validation [--mocap PATH] [--params JSON ...]
        [--seeds N] [--jobs N] [--quick] [--out DIR]

For each parameter set of ``--params`` (a JSON dict of what changes from the
defaults; ``{}`` is the defaults themselves), fits
``Pipeline([MocapNormalizer(), GRUSequenceRegressor(**params)])`` once per
fold and seed and writes ``DIR/defaults_validation.md`` and ``.json``. Each
fold holds out one block of 550 frames of the training part's long recording
(sequence 3, frames 0 to 2,502) and trains on the rest of the training part;
the block is scored as the protocol scores its test part (next-step MSE, and
the rollout error 25 frames ahead from every seed point). The fits never
read the test part; the protocol's units that the scores are in are
Taylor's z-scores over the whole file (the test part included), as the
protocol fixes them.

The 500-frame validation tail alone is the end of one recording, and
defaults chosen on it did worse on the test part; four blocks from the whole
recording give a choice that rests on more of the data. The first blocks
are harder to predict than the last, so compare candidates block by block.
"""

import json
import time
import warnings

import numpy as np
from joblib import Parallel, delayed
from sklearn.pipeline import Pipeline

from skgru import GRUSequenceRegressor
from skgru.datasets import load_mit_walking
from skgru.forecasting import PipelineForecaster, metrics, protocol_data
from skgru.preprocessing import MocapNormalizer

from .._output import publish
from . import _mit_study

#: The held-out blocks: frames of sequence 3's training part.
BLOCKS = ((0, 550), (650, 1200), (1300, 1850), (1952, 2502))
#: Pieces of sequence 3 shorter than this around a block are not trained on.
_MIN_PIECE = 100


def folds(data, blocks=BLOCKS):
    """``(raw training sequences, held-out block in protocol units)`` for each block."""
    first, second, long = data.raw_train
    for start, stop in blocks:
        pieces = [p for p in (long[:start], long[stop:]) if len(p) >= _MIN_PIECE]
        yield [first, second, *pieces], data.protocol.transform(long[start:stop])


def fit_pipeline(train, params, seed):
    """``Pipeline([MocapNormalizer(), GRUSequenceRegressor(**params)])`` fitted on ``train``.

    Returns the pipeline and the seconds its fit took.
    """
    pipeline = Pipeline(
        [
            ("normalize", MocapNormalizer()),
            ("gru", GRUSequenceRegressor(random_state=seed, **params)),
        ]
    )
    return fit_timed(pipeline, train)


def fit_timed(pipeline, train):
    """``pipeline`` fitted on ``train`` (its warnings silenced), and the seconds the fit took."""
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipeline.fit(train)
    return pipeline, time.perf_counter() - start


def score_fold(train, held_out, protocol, params, seed):
    """The pipeline with ``params`` fitted on ``train``, scored on ``held_out``.

    ``protocol`` is the normaliser whose units ``held_out`` is in.
    """
    pipeline, seconds = fit_pipeline(train, params, seed)
    forecaster = PipelineForecaster(pipeline, protocol)
    curve = metrics.rollout_mse(forecaster.rollout, held_out)
    return {
        "next_step": metrics.teacher_forced_mse(forecaster.next_step, held_out),
        "h25": float(curve[-1]),
        "fit_seconds": seconds,
        "n_iter": int(pipeline[-1].n_iter_),
    }


def run(mocap, param_sets, seeds, *, quick=False, n_jobs=2):
    data = protocol_data(load_mit_walking(mocap))
    blocks = BLOCKS[-2:] if quick else BLOCKS
    splits = list(folds(data, blocks))
    candidates = []
    for params in param_sets:
        fitted = dict(params, hidden_size=4, max_iter=2) if quick else params
        scores = Parallel(n_jobs=n_jobs)(
            delayed(score_fold)(train, held_out, data.protocol, fitted, seed)
            for seed in seeds
            for train, held_out in splits
        )
        shape = (len(seeds), len(blocks))
        by_fold = {
            key: np.array([s[key] for s in scores]).reshape(shape).mean(axis=0).tolist()
            for key in ("next_step", "h25")
        }
        candidates.append(
            {
                "params": params,
                "next_step": float(np.mean(by_fold["next_step"])),
                "h25": float(np.mean(by_fold["h25"])),
                "by_fold": by_fold,
                "fit_seconds": float(np.median([s["fit_seconds"] for s in scores])),
                "n_iter": float(np.mean([s["n_iter"] for s in scores])),
            }
        )
    return {"blocks": [list(b) for b in blocks], "seeds": list(seeds), "candidates": candidates}


def markdown(results):
    blocks = ", ".join(f"{a}-{b}" for a, b in results["blocks"])
    lines = [
        "# The defaults cross-validated over blocks of the training part",
        "",
        f"Held-out blocks of sequence 3 (frames {blocks}); seeds {results['seeds']}; "
        "per-feature MSE in z-units, the mean over seeds.",
        "",
        "| parameters | next-step, mean | next-step by block | h=25, mean | "
        "h=25 by block | fit s (median) | epochs |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in results["candidates"]:
        label = json.dumps(c["params"]) if c["params"] else "defaults"
        folds_ns = " / ".join(f"{v:.4f}" for v in c["by_fold"]["next_step"])
        folds_h = " / ".join(f"{v:.3f}" for v in c["by_fold"]["h25"])
        lines.append(
            f"| {label} | {c['next_step']:.4f} | {folds_ns} | {c['h25']:.3f} | "
            f"{folds_h} | {c['fit_seconds']:.1f} | {c['n_iter']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = _mit_study.parser(
        "python -m benchmarks.studies.defaults_validation",
        __doc__.split("\n")[0],
        changed_from="the defaults",
        example='{"ema_momentum": 0}',
        seeds=2,
    )
    args = _mit_study.parse(parser, argv)
    results = run(args.mocap, args.params, range(args.seeds), quick=args.quick, n_jobs=args.jobs)
    return publish(args.out, "defaults_validation", results, markdown(results))


if __name__ == "__main__":
    raise SystemExit(main())
