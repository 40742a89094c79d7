"""DIR/report.md and DIR/report.json: the reproduction's numbers, claim by claim.

The JSON holds every number under stable keys (undefined values, such as
the gait period of a motion that does not move, are null); the markdown
shows the same numbers as tables, each quality target marked met or missed.
"""

import json
import math
import os

import numpy as np

from .memory import MODELS, SOLVERS
from .motion import RECURRENT

SCHEMA_VERSION = 1

GAIT_PERIOD = 33.5
GAIT_TOLERANCE = 0.10
STD_RATIO_RANGE = (0.7, 1.3)

#: Quality targets: key -> (description, threshold as text).
TARGETS = {
    "memory_gru_reset_after_heldout_r2": (
        "memory task, GRU (reset after), 7 units: held-out R²", ">= 0.99"),
    "memory_gru_reset_before_heldout_r2": (
        "memory task, GRU (reset before, the paper's), 7 units: held-out R²", ">= 0.99"),
    "motion_next_step_mse": ("motion, teacher-forced next-step MSE (test)", "<= 0.042"),
    "motion_rollout_h25_mse": ("motion, open-loop rollout MSE at 25 steps (test)", "<= 0.51"),
    "motion_long_std_ratio": (
        "motion, 1,000 generated frames: median std ratio of frames 300-1,000", "in [0.7, 1.3]"),
    "motion_long_gait_period": (
        "motion, 1,000 generated frames: gait period (frames)", "33.5 ± 10% (30.15-36.85)"),
    "motion_long_no_blow_up": (
        "motion, 1,000 generated frames: no value outside [-10, 10]", "no blow-up"),
}


def _clean(value):
    """JSON-safe copy: numpy scalars and arrays to Python, NaN and inf to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def _status(met):
    return "not run" if met is None else ("met" if met else "missed")


def evaluate_targets(memory, motion):
    """Each quality target's value and status; motion targets are "not run" without data."""
    paper = memory["paper_task"]["adam"]
    values = {
        "memory_gru_reset_after_heldout_r2": paper["gru_reset_after"]["heldout_r2"],
        "memory_gru_reset_before_heldout_r2": paper["gru_reset_before"]["heldout_r2"],
    }
    met = {key: values[key] >= 0.99 for key in values}
    if motion is not None:
        gru = motion["models"]["gru"]
        period = gru["long"]["gait_period"]
        values.update(
            motion_next_step_mse=gru["next_step_mse"],
            motion_rollout_h25_mse=gru["rollout_mse"]["h25"],
            motion_long_std_ratio=gru["long"]["std_ratio_median"],
            motion_long_gait_period=period,
            motion_long_no_blow_up=not gru["long"]["blow_up"],
        )
        low, high = STD_RATIO_RANGE
        met.update(
            motion_next_step_mse=values["motion_next_step_mse"] <= 0.042,
            motion_rollout_h25_mse=values["motion_rollout_h25_mse"] <= 0.51,
            motion_long_std_ratio=low <= values["motion_long_std_ratio"] <= high,
            motion_long_gait_period=bool(
                np.isfinite(period) and abs(period - GAIT_PERIOD) <= GAIT_TOLERANCE * GAIT_PERIOD),
            motion_long_no_blow_up=values["motion_long_no_blow_up"],
        )
    out = {}
    for key, (description, threshold) in TARGETS.items():
        out[key] = {
            "description": description,
            "threshold": threshold,
            "value": values.get(key),
            "status": _status(met.get(key)),
        }
    return out


def _mean(sweep, solver, model, lag):
    return sweep[solver][model][str(lag)]["mean"]


def optimiser_finding(memory):
    """A sentence, computed from the numbers, on where the paper's contrast comes from."""
    paper = memory["paper_task"]
    sweep = memory["lag_sweep"]
    parts = []
    for solver in paper:
        gru = paper[solver]["gru_reset_before"]["heldout_r2"]
        tanh = paper[solver]["tanh"]["heldout_r2"]
        verdict = ("the tanh RNN fails where the GRU succeeds" if gru - tanh >= 0.1
                   else "the tanh RNN does about as well as the GRU" if abs(gru - tanh) < 0.1
                   else "the tanh RNN does better than the paper's GRU")
        parts.append(f"With {SOLVERS[solver][0]} on the paper's task (lag 5), {verdict} "
                     f"(held-out R² {tanh:.3f} for tanh, {gru:.3f} for the paper's GRU).")
    leads = {}
    for solver in sweep:
        lags = sorted(int(k) for k in sweep[solver]["tanh"])
        gaps = []
        for lag in lags:
            best_gru = max(_mean(sweep, solver, m, lag) for m in sweep[solver] if m != "tanh")
            gaps.append((lag, best_gru - _mean(sweep, solver, "tanh", lag)))
        wide = [lag for lag, gap in gaps if gap >= 0.1]
        leads[solver] = wide
        if wide:
            parts.append(f"With {SOLVERS[solver][0]}, the GRU leads the tanh RNN by at least "
                         f"0.1 in R² from lag {wide[0]} on the lags tried "
                         f"({', '.join(str(lag) for lag in wide)}).")
        else:
            parts.append(f"With {SOLVERS[solver][0]}, the GRU never leads the tanh RNN by "
                         f"0.1 in R² at the lags tried ({', '.join(map(str, lags))}).")
    sgd_only = [s for s in leads if leads[s] and s != "adam"]
    if not any(leads.values()):
        parts.append("So in these runs neither the paper's optimiser nor longer lags "
                     "reproduce the paper's contrast: the tanh RNN comes within 0.1 R² of the "
                     "GRU, or beats it, at every lag and with both optimisers.")
    elif leads.get("adam"):
        parts.append("So the contrast shows at longer lags, not only with the paper's "
                     "optimiser.")
    elif sgd_only:
        parts.append("So the contrast shows with plain SGD and not with Adam: it comes from "
                     "the optimiser.")
    return " ".join(parts)


def _f(value, digits=3):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.{digits}f}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _r2s(memory, model, key="heldout_r2"):
    paper = memory["paper_task"]
    return "; ".join(f"{_f(paper[solver][model][key])} with {SOLVERS[solver][0]}"
                     for solver in paper if model in paper[solver])


def _claims(memory, motion, n_generate):
    rows = [
        ["a GRU with 7 units learns the memory task", "fits it (figure 4)",
         f"held-out R², the paper's GRU (reset before): {_r2s(memory, 'gru_reset_before')}. "
         f"torch's GRU (reset after): {_r2s(memory, 'gru_reset_after')}"],
        ["a tanh RNN with 7 units cannot learn it", "fails (figure 4)",
         f"held-out R², tanh RNN: {_r2s(memory, 'tanh')}"],
    ]
    if motion is not None:
        gru = motion["models"]["gru"]
        rows.append([
            "a GRU with 120 units, trained on next-frame prediction, generates walking of "
            "any length after a 50-frame seed", "shown in figures 6 and 7",
            f"{n_generate} generated frames: median std ratio "
            f"{_f(gru['long']['std_ratio_median'], 2)}, gait period "
            f"{_f(gru['long']['gait_period'], 1)} frames (real: "
            f"{_f(motion['data']['real_gait_period'], 1)}), blow-up: {_f(gru['long']['blow_up'])}",
        ])
    else:
        rows.append(["a GRU with 120 units generates walking of any length after a 50-frame "
                     "seed", "shown in figures 6 and 7", "not run (no MIT walking file)"])
    return rows


def markdown(report):
    """report.md's text from the report's dictionary."""
    memory, motion = report["memory"], report["motion"]
    out = ["# skgru reproduction of Pezeshki (2015), *Sequence Modeling using Gated "
           "Recurrent Neural Networks*", ""]
    machine = report["machine"]
    out += [
        f"Run: {'quick (reduced sizes: not the reported numbers)' if report['quick'] else 'full'}"
        f", wall time {report['wall_time_s']:.0f} s, on {machine['cpu_count']} CPU core(s) "
        f"({machine['processor']}, {machine['platform']}), torch threads per fit "
        f"{machine['torch_threads']}, parallel jobs {machine['n_jobs']}; python "
        f"{machine['python']}, torch {machine['torch']}, scikit-learn {machine['sklearn']}, "
        f"numpy {machine['numpy']}, skgru {report['skgru_version']}.", "",
        "## The paper's claims and our numbers", "",
        _table(["claim", "the paper", "skgru"],
               _claims(memory, motion, report["settings"]["motion"]["n_generate"])), "",
        "## Quality targets", "",
        _table(["target", "threshold", "ours", "status"], [
            [t["description"], t["threshold"],
             _f(t["value"], 4) if not isinstance(t["value"], bool) else _f(t["value"]),
             t["status"]] for t in report["targets"].values()
        ]), "",
    ]

    settings = report["settings"]["memory"]
    out += ["## Memory task", "",
            f"{settings['n_sequences']} sequences x {settings['n_timesteps']} steps x 2 inputs, "
            f"target x[t-{settings['lags'][0]}, 0] + x[t-{settings['lags'][1]}, 1], "
            f"{settings['hidden_size']} hidden units, minibatches of {settings['batch_size']}, "
            f"at most {settings['max_iter']} epochs (training stops earlier when the loss stops "
            f"improving). Held-out R² is on sequences drawn with another seed.", "",
            _table(["model", "optimiser", "train R²", "held-out R²", "epochs"], [
                [MODELS[m][0], SOLVERS[s][0], _f(v["train_r2"], 4), _f(v["heldout_r2"], 4),
                 v["n_iter"]]
                for s, by_model in memory["paper_task"].items() for m, v in by_model.items()
            ]), "",
            "![figure 4](figure4_memory.png)", "",
            "### R² against the lag", "",
            f"At lag L the target is x[t - round(3L/5), 0] + x[t - L, 1] (L = 5 is the paper's "
            f"task), sequences of max({settings['n_timesteps']}, L + "
            f"{settings['sweep_steps_after_lag']}) steps; held-out R², mean ± std over seeds "
            f"{', '.join(map(str, settings['sweep_seeds']))}.", ""]
    sweep = memory["lag_sweep"]
    lags = sorted({int(k) for s in sweep.values() for m in s.values() for k in m})
    out += [_table(["model", "optimiser"] + [f"lag {lag}" for lag in lags], [
        [MODELS[m][0], SOLVERS[s][0]] + [
            f"{v[str(lag)]['mean']:.3f} ± {v[str(lag)]['std']:.3f}" for lag in lags]
        for s, by_model in sweep.items() for m, v in by_model.items()
    ]), "", "![lag sweep](lag_sweep.png)", "",
        "At lag L the network has to hold the last L values of the second input and the "
        "last round(3L/5) of the first, which 7 units cannot store exactly from lag 10 on "
        "(R² near 0.5 means about one of the two inputs is recalled).", "",
        f"**The optimiser question.** {memory['finding']}", ""]

    out += ["## Motion: MIT walking, next-frame prediction and generation", ""]
    if motion is None:
        out += [report["motion_data"]["how_to_get"], ""]
    else:
        data = motion["data"]
        ar = motion["validation"]["ridge_ar"]
        out += [
            f"Protocol split: {data['train_frames']} training frames, {data['test_frames']} "
            f"test frames; {data['units']}. Errors are per-feature MSE on the test part. "
            f"The ridge AR's order and penalty (k = {ar['order']}, lambda = {ar['alpha']:g}) "
            f"were chosen on the validation tail (the last {data['validation_frames']} "
            "training frames of sequence 3) by the mean rollout error over h = 1..25; so were "
            "the recurrent models' hyper-parameters.", "",
            _table(["model", "next-step (teacher-forced)", "h=1", "h=5", "h=10", "h=25",
                    "mean h=1..25"], [
                [m["label"], _f(m["next_step_mse"])] + [
                    _f(m["rollout_mse"][k]) for k in ("h1", "h5", "h10", "h25", "mean_1_25")]
                for m in motion["models"].values()
            ]), "",
            f"Long generation from the first 50 test frames: "
            f"{report['settings']['motion']['n_generate']} frames (statistics over "
            f"generated frames {report['settings']['motion']['long_window'][0]}-"
            f"{report['settings']['motion']['long_window'][1]}; the real gait period of "
            f"{data['gait_feature']} is {_f(data['real_gait_period'], 1)} frames).", "",
            _table(["model", "median std ratio", f"gait period ({data['gait_feature']})",
                    "blow-up", "max |z|"], [
                [m["label"], _f(m["long"]["std_ratio_median"]), _f(m["long"]["gait_period"], 1),
                 _f(m["long"]["blow_up"]), _f(m["long"]["max_abs"], 2)]
                for m in motion["models"].values()
            ]), "",
            "Recurrent models: " + "; ".join(
                f"{motion['models'][k]['label']}: {motion['models'][k]['n_iter']} epochs in "
                f"{motion['models'][k]['fit_time_s']:.0f} s"
                for k in RECURRENT if k in motion["models"]) + ". Parameters: "
            + ", ".join(f"{k}={v!r}" for k, v in report["settings"]["motion"]
                        ["recurrent_params"].items()) + ".", "",
            "![figure 6](figure6_train_seed.png)", "",
            "![figure 7](figure7_test_seed.png)", "",
            "![filmstrip](filmstrip.png)", "",
            "![generated walking](generated_walk.gif)", "",
        ]
    out += ["## Files", ""] + [f"- `{name}`" for name in report["figures"].values()] + [""]
    return "\n".join(out)


def write(report, out_dir):
    """Write report.json and report.md into ``out_dir``; returns their paths."""
    clean = _clean(report)
    json_path = os.path.join(out_dir, "report.json")
    md_path = os.path.join(out_dir, "report.md")
    with open(json_path, "w", encoding="utf-8") as f:
        json.dump(clean, f, indent=2, sort_keys=False)
        f.write("\n")
    with open(md_path, "w", encoding="utf-8") as f:
        f.write(markdown(clean))
    return md_path, json_path
