"""Generation at noise_scale=1 on the CMU benchmark's walking and running actions.

Usage::

    python -m benchmarks.studies.cmu_generation [--data PATH] [--setting SETTING]
        [--seeds N] [--samples N] [--frames N] [--models recipe|single ...]
        [--params JSON] [--member-params JSON]
        [--draw moments|members] [--jobs N] [--quick] [--out DIR]

For each model seed, two models are trained in one of the two settings of
:mod:`benchmarks.studies.cmu`: the motion recipe (its parameters and its 6
networks) and one ``GRUSequenceRegressor(loss="gaussian")`` with the other
parameters at their defaults (``--models`` names which of the two). With
``--setting "per action"`` (the default)
each of the two actions gets its own models, trained on its training takes;
with ``--setting "all actions"`` one pair of models is trained on every
training file of the benchmark and generates both actions. ``--params``
changes both models' networks, ``--member-params`` the recipe's
``member_params`` (``'[{}]'`` trains its networks all alike) and ``--draw``
how the recipe draws each frame (:meth:`skgru.SeedEnsembleRegressor.sample`).
In the models' units (the 70 modelled columns, z-scored with the
benchmark's statistics), seeded with the first 50 frames of the action's
test take after its first (whose two columns hold an
artifact of the release, 32 standard deviations away):

* **long generation**: ``--samples`` samples of ``--frames`` frames at
  ``noise_scale=1``; a blow-up is a value outside [-10, 10]; the median std
  ratio (over the columns that move in the action) is measured from frame
  300 on against the action's training takes, whose own largest value
  (without their first frames) is given beside it;
* **NPSS** (:func:`skgru.mocap.npss`) against the real continuation of the
  test take (its frames after the seed), of the rollout of the means and of
  one sample at ``noise_scale=1``;
* **diversity** of 10 samples over 100 frames from that seed
  (:func:`skgru.mocap.sample_diversity`);
* **coverage**: for each of the protocol's 8 test windows, 100 samples of
  25 frames from its 50 seed frames; the share of the real values 25 frames
  ahead inside the samples' central 95% (:func:`skgru.mocap.sample_coverage`);
* **in the action**: the share of the long samples' frames from frame 300
  on whose nearest frame among every training file of the benchmark (all
  actions, without their first frames) belongs to the action generated.

The same measures for a ridge AR (order and penalty chosen on the training
takes, as in :mod:`benchmarks.studies.cmu`) with Gaussian residuals, and the
NPSS of its mean rollout and of zero velocity. The std ratios and the
largest value of the training takes are always the action's own. The test
take is only ever scored: nothing is chosen on it. It writes
``DIR/cmu_generation.md`` and ``.json`` (``cmu_generation_all_actions`` for
the second setting).
"""

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning
from sklearn.neighbors import KNeighborsClassifier

from skgru import GRUSequenceRegressor
from skgru.datasets import cmu_to_model, load_cmu_motion_prediction
from skgru.forecasting import RidgeAR, metrics
from skgru.mocap import npss, sample_coverage, sample_diversity
from skgru.reproduce.motion_settings import MotionSettings

from .._output import publish
from . import _ensemble_options
from .cmu import (
    DEFAULT_DATA,
    DEFAULT_OUT,
    SETTINGS,
    make_recipe,
    select_ridge,
    training_sequences,
    zero_velocity,
)

ACTIONS = ("walking", "running")
MODELS = ("recipe", "single")
#: Generated frames before this are not measured: the seed's pull has worn off.
MEASURED_FROM = 300
DIVERSITY_SAMPLES, DIVERSITY_FRAMES = 10, 100
COVERAGE_SAMPLES = 100


def make_model(name, seed, quick=False, params=None, member_params=None):
    """The recipe, or one Gaussian network with the other parameters at their defaults.

    ``params`` changes the parameters of the recipe's networks (before its
    ``member_params``) or of the single network; ``member_params``, if
    given, replaces the recipe's.
    """
    params = {} if params is None else params
    if name == "recipe":
        model = make_recipe(seed, MotionSettings.quick() if quick else None)
        if member_params is not None:
            model.set_params(member_params=member_params)
        return model.set_params(**{f"estimator__{k}": v for k, v in params.items()})
    model = GRUSequenceRegressor(loss="gaussian", random_state=seed)
    if quick:
        model.set_params(hidden_size=8, max_iter=2)
    return model.set_params(**params)


def action_data(data, action):
    """The action's training takes and its test take from its second frame, in the models' units.

    The first frame of every file of the release holds, in two columns that
    are 0 elsewhere, a value 32 standard deviations away: the generations
    start after it, and the training takes' largest value leaves it out.
    """
    train = [cmu_to_model(data, take) for take in data.train[action]]
    return train, cmu_to_model(data, data.test[action][1:])


def measure(
    sample, train, test, windows, n_samples, n_frames, seed_length, fitted=None, in_action=None
):
    """The measures of a sampler ``sample(seeds, n_steps, noise_scale, random_state)``.

    ``windows`` are the protocol's test windows in the models' units, (8,
    seed_length + 25, d). ``train`` are the action's takes, which the std
    ratios compare with; ``fitted`` the takes the model was trained on
    (``train`` if not given), whose channels within 10 (without each take's
    first frame) tell the blow-ups that leave the data. ``in_action``, if
    given, says of frames (m, d) which look like the action (a boolean
    array, :func:`nearest_action`): ``"in_action"`` is the share of the
    long samples' measured frames that do, NaN where a sample is not finite.
    """
    seed, real = test[None, :seed_length], test[seed_length:]
    long = sample(np.repeat(seed, n_samples, axis=0), n_frames, 1.0, 0)
    out = long_sample_measures(long, train, train if fitted is None else fitted)
    out["npss_mean"] = npss(real, sample(seed, real.shape[0], 0.0, 0)[0])
    out["npss_sampled"] = _finite_or_nan(npss, real, sample(seed, real.shape[0], 1.0, 0)[0])
    if in_action is not None:
        measured = long[:, MEASURED_FROM:].reshape(-1, long.shape[-1])
        # Distances from values far beyond the data overflow; such a sample
        # is not the action either way, and is counted as a blow-up above.
        sane = np.isfinite(measured).all() and np.abs(measured).max() < 1e100
        out["in_action"] = float(np.mean(in_action(measured))) if sane else float("nan")
    draws = sample(np.repeat(seed, DIVERSITY_SAMPLES, axis=0), DIVERSITY_FRAMES, 1.0, 0)
    out["diversity"] = _finite_or_nan(sample_diversity, draws)
    seeds, truth = windows[:, :seed_length], windows[:, -1]
    ahead = sample(
        np.repeat(seeds, COVERAGE_SAMPLES, axis=0), windows.shape[1] - seed_length, 1.0, 0
    )
    ahead = ahead[:, -1].reshape(len(seeds), COVERAGE_SAMPLES, -1)
    out["coverage_95"] = (
        float(np.mean([sample_coverage(a, t) for a, t in zip(ahead, truth)]))
        if np.isfinite(ahead).all()
        else float("nan")
    )
    return out


def long_sample_measures(long, train, fitted):
    """The blow-ups, the largest value and the std ratios of long samples (n, frames, d).

    A blow-up is a sample with a value beyond :data:`~skgru.forecasting.metrics.BLOW_UP`
    (or one that is not finite); it is beyond the data where that value is in
    a channel that the takes ``fitted`` keep within it (without their first
    frames). Each sample's std ratio is the median, over the channels that
    move in the takes ``train``, of its std from frame ``MEASURED_FROM`` on
    over theirs (without their first frames too, whose artifact would move
    still channels and widen others).
    """
    within = _largest_per_channel(fitted) <= metrics.BLOW_UP
    train_std = _after_first_frames(train).std(axis=0)
    moving = train_std > 1e-6
    finite = np.isfinite(long).all(axis=(1, 2))
    part = long[:, MEASURED_FROM:, moving]
    ratios = np.median(part.std(axis=1) / train_std[moving], axis=1)
    return {
        "blow_ups": int(sum(~finite | (np.abs(long) > metrics.BLOW_UP).any(axis=(1, 2)))),
        "beyond_data": int(
            sum(~finite | (np.abs(long[..., within]) > metrics.BLOW_UP).any(axis=(1, 2)))
        ),
        "n_samples": len(long),
        "largest": float(np.abs(long).max()) if finite.all() else float("inf"),
        "std_ratio": [float(r) for r in ratios],
    }


def measure_action(sample, data, action, fitted, n_samples, n_frames):
    """:func:`measure` of a sampler generating ``action``, trained on the takes ``fitted``.

    The std ratios compare with the action's own takes in either setting,
    the seeds and the coverage windows are its test take's, and "in the
    action" is told by :func:`nearest_action`.
    """
    own, test = action_data(data, action)
    windows = cmu_to_model(data, data.test_windows[action])
    in_action = nearest_action(data, action)
    return measure(
        sample,
        own,
        test,
        windows,
        n_samples,
        n_frames,
        data.seed_length,
        fitted=fitted,
        in_action=in_action,
    )


def nearest_action(data, action):
    """Whether each of frames (m, d), in the models' units, is nearest to a frame of ``action``.

    The frames compared with are those of every training file of the
    benchmark, without each file's first frame (the release's artifact),
    each labelled with its file's action.
    """
    frames, labels = [], []
    for name, takes in data.train.items():
        for take in takes:
            part = cmu_to_model(data, take)[1:]
            frames.append(part)
            labels += [name] * len(part)
    labeller = KNeighborsClassifier(n_neighbors=1).fit(np.concatenate(frames), labels)
    return lambda x: labeller.predict(x) == action


def _after_first_frames(takes):
    """The frames of ``takes`` without each take's first frame (the release's artifact)."""
    return np.concatenate([take[1:] for take in takes])


def _largest_per_channel(takes):
    """Each channel's largest |value| over ``takes``, without their first frames (the artifact)."""
    return np.abs(_after_first_frames(takes)).max(axis=0)


def _finite_or_nan(measure_of, *arrays):
    return measure_of(*arrays) if all(np.isfinite(a).all() for a in arrays) else float("nan")


def fitted_takes(data, setting, action):
    """The takes that a setting's models are trained on, in the models' units.

    "all actions" trains on every training file of the benchmark, as
    :mod:`benchmarks.studies.cmu` does; "per action" on the action's takes.
    """
    return [cmu_to_model(data, take) for take in training_sequences(data, setting, action)]


def _fit_and_measure(
    data,
    actions,
    name,
    seed,
    n_samples,
    n_frames,
    quick,
    params,
    member_params=None,
    draw=None,
    setting="per action",
):
    """Fit one model of the setting and measure its generation of each of ``actions``.

    The "all actions" setting's one model generates both actions; one row
    per action comes back.
    """
    train = fitted_takes(data, setting, actions[0])
    model = make_model(name, seed, quick, params, member_params)
    # How the recipe's ensemble draws; one network has nothing to choose.
    how = {} if name != "recipe" or draw is None else {"draw": draw}
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(train)
    seconds = time.perf_counter() - start

    def sample(seeds, n_steps, noise_scale, random_state):
        return model.sample(
            seeds, n_steps, noise_scale=noise_scale, random_state=random_state, **how
        )

    rows = []
    for one in actions:
        result = measure_action(sample, data, one, train, n_samples, n_frames)
        rows.append({"action": one, "model": name, "seed": seed, "fit_seconds": seconds, **result})
    return rows


def _ridge_choices(data, setting, quick):
    """The ridge AR's order and penalty for each action: one choice serves all the files."""
    grid = {"orders": (1, 3), "alphas": (1.0,)} if quick else {}
    if setting == "all actions":
        return dict.fromkeys(ACTIONS, select_ridge(data, setting, ACTIONS[0], **grid))
    return {action: select_ridge(data, setting, action, **grid) for action in ACTIONS}


def _baselines(data, action, n_samples, n_frames, choice, setting="per action"):
    """The ridge AR of the setting with Gaussian residuals, and the NPSS of zero velocity.

    ``choice`` is the ridge AR's order and penalty (:func:`_ridge_choices`).
    """
    order, alpha = choice
    train = fitted_takes(data, setting, action)
    own, test = action_data(data, action)
    ridge = RidgeAR(order, alpha).fit(train)
    # Residuals of the steps with a full history behind them.
    residuals = np.concatenate([ridge.next_step(s)[order - 1 : -1] - s[order:] for s in train])
    std = residuals.std(axis=0)

    def sample(seeds, n_steps, noise_scale, random_state):
        return ridge.rollout(seeds, n_steps, noise_scale * std, random_state)

    ridge_row = measure_action(sample, data, action, train, n_samples, n_frames)
    seed, real = test[None, : data.seed_length], test[data.seed_length :]
    zero = npss(real, zero_velocity(seed, real.shape[0])[0])
    largest = float(_largest_per_channel(own).max())
    return {
        "ridge": {"order": order, "alpha": alpha, **ridge_row},
        "zero_velocity_npss": zero,
        "train_largest": largest,
        "fitted_largest": float(_largest_per_channel(train).max()),
        "continuation_frames": int(real.shape[0]),
    }


def run(
    data_path,
    *,
    seeds=3,
    n_samples=5,
    n_frames=2000,
    jobs=2,
    quick=False,
    params=None,
    member_params=None,
    draw="moments",
    setting="per action",
    models=MODELS,
):
    start = time.perf_counter()
    models = tuple(m for m in MODELS if m in models)
    data = load_cmu_motion_prediction(data_path)
    # One model generates both actions when it is trained on all of them.
    served = [ACTIONS] if setting == "all actions" else [(a,) for a in ACTIONS]
    # The longest fits first, so that they do not run alone at the end.
    tasks = sorted(
        ((a, m, s) for a in served for m in models for s in range(seeds)),
        key=lambda task: task[1] != "recipe",
    )
    runs = Parallel(n_jobs=jobs)(
        delayed(_fit_and_measure)(
            data, a, m, s, n_samples, n_frames, quick, params or {}, member_params, draw, setting
        )
        for a, m, s in tasks
    )
    fits = [row for rows in runs for row in rows]
    fits.sort(key=lambda f: (ACTIONS.index(f["action"]), MODELS.index(f["model"]), f["seed"]))
    choices = _ridge_choices(data, setting, quick)
    baselines = {a: _baselines(data, a, n_samples, n_frames, choices[a], setting) for a in ACTIONS}
    targets = {
        f"{action}, {name}: no blow-up at noise_scale=1": not any(
            f["blow_ups"] for f in fits if f["action"] == action and f["model"] == name
        )
        for action in ACTIONS
        for name in models
    }
    return {
        "mode": "quick" if quick else "full",
        "setting": setting,
        "seeds": list(range(seeds)),
        "params": dict(params or {}),
        "member_params": member_params,
        "draw": draw,
        "models": list(models),
        "n_samples": n_samples,
        "n_frames": n_frames,
        "fits": fits,
        "baselines": baselines,
        "targets": targets,
        "elapsed_s": time.perf_counter() - start,
    }


def label(name, params):
    if name == "recipe":
        return "recipe (6 networks)"
    loss = params.get("loss", "gaussian")
    return f'one network, loss="{loss}", the other parameters at their defaults'


def _num(value, digits=2):
    # A diverging rollout reaches values that fixed-point notation spells out digit by digit.
    return f"{value:.{digits}f}" if abs(value) < 1e4 else f"{value:.2e}"


def _span(values, digits=2):
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return "n/a"
    low, high = _num(min(values), digits), _num(max(values), digits)
    return low if low == high else f"{low} to {high}"


def markdown(result):
    n = result["n_samples"] * len(result["seeds"])
    lines = [
        "# Generation at noise_scale=1 on CMU walking and running",
        "",
        (
            "One model of each kind trained on every training file of the benchmark "
            "generates both actions."
            if result.get("setting") == "all actions"
            else "Each action's models are trained on its own training takes."
        ),
        "",
        f"Seeds {result['seeds']} of the model; {result['n_samples']} samples of "
        f"{result['n_frames']} frames per fit, std ratios from frame {MEASURED_FROM}; "
        "seeded with the test take's frames 1-50, NPSS against its frames after them, "
        "coverage on the 8 test "
        "windows. Ranges over the seeds (and the samples), lowest to highest.",
        "",
        *(
            [f"Parameters changed in both models: `{json.dumps(result['params'])}`.", ""]
            if result.get("params")
            else []
        ),
        *(
            [f"The recipe's members varied by `{json.dumps(result['member_params'])}`.", ""]
            if result.get("member_params") is not None
            else []
        ),
        f'The recipe draws its frames with `draw="{result["draw"]}"`.',
        "",
        "| action | model | blow-ups | beyond the data | largest | median std ratio | "
        "NPSS, mean rollout | NPSS, sampled | diversity | coverage 95% | in the action |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for action in ACTIONS:
        base = result["baselines"][action]
        for name in result.get("models", MODELS):
            fits = [f for f in result["fits"] if f["action"] == action and f["model"] == name]
            lines.append(
                f"| {action} | {label(name, result['params'])} | "
                f"{sum(f['blow_ups'] for f in fits)} of {n} | "
                f"{sum(f['beyond_data'] for f in fits)} of {n} | "
                f"{_num(max(f['largest'] for f in fits), 1)} | "
                f"{_span([r for f in fits for r in f['std_ratio']])} | "
                f"{_span([f['npss_mean'] for f in fits])} | "
                f"{_span([f['npss_sampled'] for f in fits])} | "
                f"{_span([f['diversity'] for f in fits])} | "
                f"{_span([f['coverage_95'] for f in fits], 3)} | "
                f"{_span([f['in_action'] for f in fits])} |"
            )
        ridge = base["ridge"]
        lines.append(
            f"| {action} | ridge AR({ridge['order']}), lambda={ridge['alpha']:g}, Gaussian "
            f"residuals | {ridge['blow_ups']} of {ridge['n_samples']} | "
            f"{ridge['beyond_data']} of {ridge['n_samples']} | "
            f"{_num(ridge['largest'], 1)} | "
            f"{_span(ridge['std_ratio'])} | {ridge['npss_mean']:.2f} | "
            f"{ridge['npss_sampled']:.2f} | {ridge['diversity']:.2f} | "
            f"{ridge['coverage_95']:.3f} | {_span([ridge['in_action']])} |"
        )
        lines.append(
            f"| {action} | zero velocity | | | | | {base['zero_velocity_npss']:.2f} | | | | |"
        )
    lines += [
        "",
        "A blow-up is a value beyond 10; beyond the data, one in a channel that the "
        "models' training takes keep within 10. In the action: the share of the samples' "
        f"frames from frame {MEASURED_FROM} on whose nearest frame of every training file "
        "is the action's. The action's training takes' own largest "
        "|z| (without their first frames), and the frames NPSS compares:",
        "",
    ]
    for action in ACTIONS:
        base = result["baselines"][action]
        lines.append(
            f"- {action}: {base['train_largest']:.2f}; {base['continuation_frames']} frames"
        )
    if result.get("setting") == "all actions":
        largest = result["baselines"][ACTIONS[0]]["fitted_largest"]
        lines.append(f"- every training file: {largest:.2f}")
    lines += ["", "| target | met |", "|---|---|"]
    lines += [f"| {t} | {'met' if met else 'missed'} |" for t, met in result["targets"].items()]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.studies.cmu_generation", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument(
        "--setting",
        choices=SETTINGS,
        default="per action",
        help='train each action\'s models on its takes, or one pair on "all actions"',
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--samples", type=int, default=5)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument(
        "--models",
        nargs="+",
        choices=MODELS,
        default=list(MODELS),
        help="which models to train: the recipe, the single Gaussian network, or both",
    )
    parser.add_argument(
        "--params",
        type=json.loads,
        default={},
        help="JSON dict of parameters changed in both models, e.g. "
        '\'{"loss": "gaussian_mixture", "input_noise": 0.2}\'',
    )
    _ensemble_options.add_arguments(parser, ensemble="the recipe", several_draws=False)
    parser.add_argument("--jobs", type=int, default=2, help="fits run in parallel")
    parser.add_argument(
        "--quick", action="store_true", help="one seed, tiny networks: checks the command"
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    if args.frames <= MEASURED_FROM + 1:
        parser.error(f"--frames must be above {MEASURED_FROM + 1}: std ratios start there")
    if args.samples < 1:
        parser.error("--samples must be at least 1")
    if not isinstance(args.params, dict):
        parser.error("--params must be a JSON object")
    _ensemble_options.check(parser, args)
    result = run(
        args.data,
        seeds=1 if args.quick else args.seeds,
        n_samples=args.samples,
        n_frames=args.frames,
        jobs=args.jobs,
        quick=args.quick,
        params=args.params,
        member_params=args.member_params,
        draw=args.draw,
        setting=args.setting,
        models=args.models,
    )
    stem = "cmu_generation" + ("_all_actions" if args.setting == "all actions" else "")
    return publish(args.out, stem, result, markdown(result))


if __name__ == "__main__":
    raise SystemExit(main())
