"""The reproduction's figures: the paper's figure 4, the lag sweep, the adding problem, motion.

matplotlib is needed (``pip install skgru[plot]``); figures are drawn on an Agg
canvas, so no display or pyplot state is involved.
"""

import os

import numpy as np

from ..mocap.html import save_html
from ..mocap.kinematics import forward_kinematics
from ..mocap.plotting import plot_feature_means, plot_filmstrip, save_gif
from .fitting import MODELS
from .memory import SOLVERS

_COLOURS = {"gru_reset_after": "#1f77b4", "gru_reset_before": "#2ca02c", "tanh": "#d62728"}


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path):
    fig.savefig(os.fspath(path), dpi=100, bbox_inches="tight")
    return os.fspath(path)


def memory_figure(scores, example, path):
    """The paper's figure 4: the two inputs, then target against output per cell.

    One column per solver; rows: the inputs, the tanh RNN, the GRU (both
    formulations) on the first held-out sequence. ``scores[solver][model]``
    gives each fit's held-out R^2, ``example`` (a
    :class:`~skgru.reproduce.memory.MemoryExample`) the sequence and outputs.
    """
    solvers = list(scores)
    fig = _figure((5.0 * len(solvers), 7.5))
    axes = fig.subplots(3, len(solvers), sharex=True, squeeze=False)
    steps = np.arange(example.target.shape[0])
    for col, solver in enumerate(solvers):
        ax = axes[0, col]
        ax.plot(steps, example.inputs[:, 0], "o-", color="#444444", ms=3, label="input 1")
        ax.plot(steps, example.inputs[:, 1], "s--", color="#999999", ms=3, label="input 2")
        ax.set_title(f"{SOLVERS[solver][0]}\ninputs of a held-out sequence", fontsize="small")
        ax.legend(fontsize="x-small", frameon=False, loc="upper right")
        rows = [("tanh",), ("gru_reset_before", "gru_reset_after")]
        for row, models in enumerate(rows, start=1):
            ax = axes[row, col]
            ax.plot(steps, example.target, "k-", lw=2.0, label="target")
            for model in models:
                if (solver, model) not in example.outputs:
                    continue
                r2 = scores[solver][model].heldout_r2
                ax.plot(
                    steps,
                    example.outputs[(solver, model)],
                    "--",
                    lw=1.5,
                    color=_COLOURS[model],
                    label=f"{MODELS[model][0]} (R² {r2:.3f})",
                )
            ax.legend(fontsize="x-small", frameon=False, loc="upper left")
        axes[1, col].set_ylabel("tanh RNN")
        axes[2, col].set_ylabel("GRU")
        axes[2, col].set_xlabel("time step")
    fig.suptitle("Memory task: y_t = x_{t-3}[0] + x_{t-5}[1], 7 hidden units", fontsize="medium")
    return _save(fig, path)


def _against_length(ax, by_model):
    """Mean and spread over seeds against a length, one line per model, log x."""
    from matplotlib.ticker import NullLocator

    for model, by_length in by_model.items():
        lengths = sorted(by_length)
        mean = np.array([by_length[k].mean for k in lengths])
        std = np.array([by_length[k].std for k in lengths])
        ax.errorbar(
            lengths,
            mean,
            yerr=std,
            marker="o",
            capsize=3,
            color=_COLOURS[model],
            label=MODELS[model][0],
        )
    ax.set_xscale("log")
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(lengths)
    ax.set_xticklabels([str(k) for k in lengths])


def lag_sweep_figure(sweep, path):
    """Held-out R^2 (mean and spread over seeds) against the lag, per solver."""
    solvers = list(sweep)
    fig = _figure((5.0 * len(solvers), 3.8))
    axes = fig.subplots(1, len(solvers), sharey=True, squeeze=False)[0]
    for ax, solver in zip(axes, solvers):
        _against_length(ax, sweep[solver])
        ax.axhline(0.99, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("lag of the second input (steps back)")
        ax.set_title(SOLVERS[solver][0], fontsize="small")
        ax.set_ylim(min(-0.05, ax.get_ylim()[0]), 1.02)
    axes[0].set_ylabel("held-out R²")
    axes[0].legend(fontsize="x-small", frameon=False, loc="lower left")
    fig.suptitle(
        "How many values each cell holds (7 hidden units, mean ± std over seeds)", fontsize="medium"
    )
    return _save(fig, path)


def adding_figure(adding, hidden_size, path):
    """The adding problem: held-out R^2 (mean and spread over seeds) against T."""
    fig = _figure((6.0, 3.8))
    ax = fig.subplots()
    _against_length(ax, adding.heldout_r2)
    ax.axhline(0.0, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("sequence length T (the first marked value is in the first half)")
    ax.set_ylabel("held-out R²")
    ax.set_ylim(min(-0.1, ax.get_ylim()[0]), 1.05)
    ax.legend(fontsize="x-small", frameon=False, loc="best")
    fig.suptitle(
        f"Adding problem: {hidden_size} hidden units, mean ± std over seeds", fontsize="medium"
    )
    return _save(fig, path)


def feature_means_figure(real, generated, seed_length, path, *, frame_rate, title):
    """Figures 6 and 7: the mean feature over time, real solid, generated dashed."""
    fig = plot_feature_means(
        real,
        generated,
        seed_length,
        generated_start=seed_length,
        frame_rate=frame_rate,
        labels=("real", "generated (GRU)"),
        title=title,
        figsize=(9.0, 3.0),
    )
    return _save(fig, path)


def generated_positions(generated, protocol, skeleton):
    """Joint positions (mm) of frames generated in protocol units."""
    channels = protocol.inverse_transform(np.asarray(generated))
    return forward_kinematics(skeleton, channels)


def filmstrip_figure(positions, skeleton, frames, path, *, frame_rate, title):
    """Stick figures of the chosen frames (those past the end are left out)."""
    frames = [f for f in frames if f < positions.shape[0]] or [0]
    fig = plot_filmstrip(positions, skeleton, frames, frame_rate=frame_rate, title=title)
    return _save(fig, path)


def walking_gif(positions, skeleton, path, *, frame_rate, step):
    """An animated GIF of every ``step``-th frame, playing in real time."""
    return save_gif(positions, skeleton, path, frame_rate=frame_rate, step=step)


def walking_page(real, generated, protocol, skeleton, path, *, frame_rate):
    """A 3-D viewer page: the real frames after the seed (protocol units), if any, beside
    the generated ones (positions, mm)."""
    motions, labels = [(generated, skeleton)], ["generated (GRU)"]
    if len(real):
        motions.insert(0, (generated_positions(real, protocol, skeleton), skeleton))
        labels.insert(0, "real continuation (test part)")
    return save_html(
        path,
        motions,
        labels=labels,
        frame_rate=frame_rate,
        title="MIT walking: generated after a 50-frame seed from the test part",
    )
