"""Drawings of motion: filmstrips, animated GIFs and feature-mean curves.

matplotlib is optional (``pip install skgru[plot]``) and imported only inside
these functions. Figures are built as :class:`matplotlib.figure.Figure` on an
Agg canvas, so nothing here touches pyplot or the interactive backend.
"""

import os

import numpy as np

from .skeleton import Skeleton

__all__ = ["plot_filmstrip", "save_gif", "plot_feature_means", "render_mit_examples"]

# Limb colours: left and right stay apart also for red-green colour blindness.
_SIDE_COLOURS = {"left": "#1f77b4", "right": "#d62728", "center": "#333333"}
# Drawn back to front: seen from the person's right, the left limbs are behind.
_SIDE_DEPTH = {"left": 0, "center": 1, "right": 2}


def _require_matplotlib():
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(
            "drawing needs matplotlib, an optional dependency; install it with "
            "`pip install skgru[plot]`"
        ) from exc
    return Figure, FigureCanvasAgg


def _new_figure(figsize, dpi):
    Figure, FigureCanvasAgg = _require_matplotlib()
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _check_positions(positions, skeleton):
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
    arr = np.asarray(positions, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1:] != (skeleton.n_joints, 3):
        raise ValueError(
            f"positions must have shape (n_frames, {skeleton.n_joints}, 3) for this skeleton, "
            f"got {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError("positions has no frames")
    if not np.all(np.isfinite(arr)):
        raise ValueError("positions contain NaN or infinite values")
    return arr


def _headings(positions, skeleton, window):
    """Heading of the body per frame (radians), smoothed over ``window`` frames.

    The left-right axis is the floor projection of (mean of the left joints
    next to the root) - (mean of the right ones); forward is that axis turned
    90 degrees clockwise. Smoothing keeps the pelvis's own swing during the
    gait visible instead of cancelling it out.
    """
    sides = np.array(skeleton.side)
    near = np.array([p == 0 for p in skeleton.parents])
    left = np.nonzero((sides == "left") & near)[0]
    right = np.nonzero((sides == "right") & near)[0]
    if not len(left) or not len(right):
        left, right = np.nonzero(sides == "left")[0], np.nonzero(sides == "right")[0]
    if not len(left) or not len(right):
        return np.zeros(positions.shape[0])
    lateral = positions[:, left, :2].mean(axis=1) - positions[:, right, :2].mean(axis=1)
    heading = np.unwrap(np.arctan2(-lateral[:, 0], lateral[:, 1]))
    if window > 1 and positions.shape[0] > 1:
        half = int(window) // 2
        padded = np.pad(heading, half, mode="edge")
        kernel = np.ones(2 * half + 1) / (2 * half + 1)
        heading = np.convolve(padded, kernel, mode="valid")
    return heading


def _side_view(frame, root_xy, heading, view):
    """Project one frame's joints (J, 3) to 2-D drawing coordinates (J, 2)."""
    c, s = np.cos(heading), np.sin(heading)
    rel = frame[:, :2] - root_xy
    forward = rel[:, 0] * c + rel[:, 1] * s
    leftward = -rel[:, 0] * s + rel[:, 1] * c
    if view == "side":  # camera on the person's right: forward is drawn to the right
        return np.stack([forward, frame[:, 2]], axis=1)
    # "front": camera in front of the person, whose left is drawn to the right
    return np.stack([leftward, frame[:, 2]], axis=1)


def _bones_back_to_front(skeleton):
    bones = skeleton.bones
    return sorted(bones, key=lambda b: _SIDE_DEPTH[skeleton.side[b[1]]])


def _draw_figure(ax, xy, skeleton, linewidth, marker_size):
    artists = []
    for parent, child in _bones_back_to_front(skeleton):
        colour = _SIDE_COLOURS[skeleton.side[child]]
        (line,) = ax.plot(
            xy[[parent, child], 0], xy[[parent, child], 1], color=colour,
            linewidth=linewidth, solid_capstyle="round", zorder=2 + _SIDE_DEPTH[skeleton.side[child]],
        )
        artists.append(line)
    colours = [_SIDE_COLOURS[s] for s in skeleton.side]
    artists.append(ax.scatter(xy[:, 0], xy[:, 1], s=marker_size, c=colours, zorder=6))
    return artists


def _add_side_legend(ax):
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=_SIDE_COLOURS["left"], linewidth=2.5, label="left limbs"),
        Line2D([], [], color=_SIDE_COLOURS["right"], linewidth=2.5, label="right limbs"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small", frameon=False)


def plot_filmstrip(
    positions,
    skeleton,
    frames,
    path=None,
    *,
    view="side",
    spacing=None,
    frame_rate=None,
    heading_window=31,
    title=None,
    figsize=None,
    dpi=100,
    linewidth=2.5,
    ax=None,
):
    """Draw stick figures of chosen frames side by side.

    Parameters
    ----------
    positions : array-like of shape (n_frames, n_joints, 3)
        Joint positions, z up (e.g. from
        :func:`~skgru.mocap.forward_kinematics`), in mm.
    skeleton : Skeleton
        Gives the bones and each joint's side (left limbs are blue, right limbs
        red, the trunk dark grey).
    frames : sequence of int
        Frame indices to draw, left to right.
    path : str or os.PathLike, default=None
        If given, the figure is also saved there (PNG by the extension).
    view : {"side", "front"}, default="side"
        ``"side"``: each figure is seen from its right, facing right (its
        heading, smoothed over ``heading_window`` frames, is turned to point
        right). ``"front"``: seen from the front.
    spacing : float, default=None
        Horizontal distance between figures, in the units of ``positions``;
        default 0.8 times the height of the tallest figure.
    frame_rate : float, default=None
        If given, labels show time in seconds; otherwise frame numbers.
    heading_window : int, default=31
        Frames over which the heading is averaged (about one stride at 30 fps).
    title : str, default=None
    figsize : tuple of 2 floats, default=None
        Default: 1.5 inch per figure (plus 1 for the legend) wide, 3.4 inches
        tall.
    dpi : float, default=100
    linewidth : float, default=2.5
    ax : matplotlib Axes, default=None
        Draw into these axes instead of a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    pos = _check_positions(positions, skeleton)
    frames = np.atleast_1d(np.asarray(frames))
    if frames.ndim != 1 or frames.size == 0 or frames.dtype.kind not in "iu":
        raise ValueError(f"frames must be a non-empty sequence of integers, got {frames!r}")
    if frames.min() < -pos.shape[0] or frames.max() >= pos.shape[0]:
        raise ValueError(f"frames must index the {pos.shape[0]} frames of positions, got {frames.tolist()}")
    frames = frames % pos.shape[0]
    if view not in ("side", "front"):
        raise ValueError(f"view must be 'side' or 'front', got {view!r}")

    if ax is None:
        if figsize is None:
            figsize = (max(3.0, 1.5 * len(frames) + 1.0), 3.4)
        fig = _new_figure(figsize, dpi)
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure

    heading = _headings(pos, skeleton, heading_window)
    height = float(np.max(pos[frames, :, 2]) - min(0.0, float(np.min(pos[frames, :, 2]))))
    if spacing is None:
        spacing = 0.8 * max(height, 1e-9)

    for slot, t in enumerate(frames):
        xy = _side_view(pos[t], pos[t, 0, :2], heading[t], view)
        xy[:, 0] += slot * spacing
        _draw_figure(ax, xy, skeleton, linewidth, marker_size=8)
        label = f"{t / frame_rate:.2f} s" if frame_rate else f"frame {t}"
        ax.text(slot * spacing, -0.06 * height, label, ha="center", va="top", fontsize="small")

    left_edge, right_edge = -0.5 * spacing, (len(frames) - 0.5) * spacing
    ax.axhline(0.0, color="#8c6d46", linewidth=1.5, zorder=1)
    ax.set_xlim(left_edge, right_edge)
    ax.set_ylim(-0.15 * height, 1.08 * height)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_ylabel("height (mm)")
    for spine in ("top", "right", "bottom"):
        ax.spines[spine].set_visible(False)
    _add_side_legend(ax)
    if title:
        ax.set_title(title)
    if path is not None:
        fig.savefig(os.fspath(path), dpi=dpi, bbox_inches="tight")
    return fig


def save_gif(
    positions,
    skeleton,
    path,
    frame_rate=30.0,
    *,
    step=1,
    start=0,
    max_frames=None,
    view="side",
    heading_window=31,
    figsize=(4.0, 4.0),
    dpi=60,
    linewidth=3.0,
):
    """Save an animated GIF of the motion, the camera following the person.

    Parameters
    ----------
    positions : array-like of shape (n_frames, n_joints, 3)
        Joint positions, z up, in mm.
    skeleton : Skeleton
    path : str or os.PathLike
        Destination ``.gif`` file.
    frame_rate : float, default=30.0
        Frame rate of ``positions``; the GIF plays at ``frame_rate / step``
        frames per second, i.e. in real time.
    step : int, default=1
        Keep every ``step``-th frame.
    start : int, default=0
        First frame to draw.
    max_frames : int, default=None
        Draw at most this many frames (after subsampling).
    view : {"side", "front"}, default="side"
        Camera position, as in :func:`plot_filmstrip`. Floor marks every
        500 mm slide past as the person walks.
    heading_window : int, default=31
        Frames over which the camera's heading is smoothed.
    figsize : tuple of 2 floats, default=(4.0, 4.0)
    dpi : float, default=60
    linewidth : float, default=3.0

    Returns
    -------
    path : str
        The path written.
    """
    _require_matplotlib()
    from matplotlib.animation import PillowWriter

    pos = _check_positions(positions, skeleton)
    if view not in ("side", "front"):
        raise ValueError(f"view must be 'side' or 'front', got {view!r}")
    if not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step must be a positive integer, got {step!r}")
    if not isinstance(start, (int, np.integer)) or not 0 <= start < pos.shape[0]:
        raise ValueError(f"start must be a frame index in [0, {pos.shape[0]}), got {start!r}")
    if max_frames is not None and (not isinstance(max_frames, (int, np.integer)) or max_frames < 1):
        raise ValueError(f"max_frames must be a positive integer or None, got {max_frames!r}")
    frame_rate = float(frame_rate)
    if not np.isfinite(frame_rate) or frame_rate <= 0:
        raise ValueError(f"frame_rate must be positive, got {frame_rate}")

    chosen = np.arange(start, pos.shape[0], step)
    if max_frames is not None:
        chosen = chosen[:max_frames]

    heading = _headings(pos, skeleton, heading_window)
    # Distance walked along the heading drives the floor marks.
    step_xy = np.diff(pos[:, 0, :2], axis=0)
    along = step_xy[:, 0] * np.cos(heading[:-1]) + step_xy[:, 1] * np.sin(heading[:-1])
    travelled = np.concatenate([[0.0], np.cumsum(along)])

    height = float(np.max(pos[chosen, :, 2]))
    half_width = 0.75 * height
    fig = _new_figure(figsize, dpi)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.96])
    writer = PillowWriter(fps=frame_rate / step)
    mark_gap = 500.0
    with writer.saving(fig, os.fspath(path), dpi):
        for t in chosen:
            ax.clear()
            xy = _side_view(pos[t], pos[t, 0, :2], heading[t], view)
            ax.axhline(0.0, color="#8c6d46", linewidth=2.0, zorder=1)
            if view == "side":
                shift = -(travelled[t] % mark_gap)
                marks = shift + mark_gap * np.arange(-3, 4)
                ax.plot(marks, np.zeros_like(marks), "|", color="#8c6d46", markersize=12, zorder=1)
            _draw_figure(ax, xy, skeleton, linewidth, marker_size=12)
            ax.set_xlim(-half_width, half_width)
            ax.set_ylim(-0.1 * height, 1.1 * height)
            ax.set_aspect("equal")
            ax.set_axis_off()
            ax.text(0.02, 0.98, f"{t / frame_rate:5.2f} s", transform=ax.transAxes,
                    va="top", fontsize="small")
            writer.grab_frame()
    return os.fspath(path)


def plot_feature_means(
    real,
    generated,
    seed_length,
    path=None,
    *,
    generated_start=0,
    frame_rate=None,
    labels=("real", "generated"),
    title=None,
    figsize=(7.0, 3.0),
    dpi=100,
    ax=None,
):
    """Plot the mean over features at each time step, real against generated.

    This is the kind of figure used to compare generated motion with the real
    continuation of its seed (the seed paper's figures 6 and 7).

    Parameters
    ----------
    real : array-like of shape (n_steps, n_features)
        The real sequence (normalised features), drawn solid.
    generated : array-like of shape (n_generated, n_features)
        The generated sequence, drawn dashed.
    seed_length : int
        Number of seed steps given to the model; the region before it is
        shaded and a vertical line marks where generation starts.
    path : str or os.PathLike, default=None
        If given, the figure is also saved there.
    generated_start : int, default=0
        Time step of ``generated[0]``: 0 when ``generated`` includes the seed,
        ``seed_length`` when it holds only the continuation.
    frame_rate : float, default=None
        If given, the time axis is in seconds; otherwise in steps.
    labels : tuple of 2 str, default=("real", "generated")
    title : str, default=None
    figsize : tuple of 2 floats, default=(7.0, 3.0)
    dpi : float, default=100
    ax : matplotlib Axes, default=None
        Draw into these axes instead of a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    real = _check_series(real, "real")
    generated = _check_series(generated, "generated")
    if real.shape[1] != generated.shape[1]:
        raise ValueError(
            f"real and generated must have the same number of features, got {real.shape[1]} "
            f"and {generated.shape[1]}"
        )
    if not isinstance(seed_length, (int, np.integer)) or seed_length < 0:
        raise ValueError(f"seed_length must be a non-negative integer, got {seed_length!r}")
    if not isinstance(generated_start, (int, np.integer)) or generated_start < 0:
        raise ValueError(f"generated_start must be a non-negative integer, got {generated_start!r}")

    if ax is None:
        fig = _new_figure(figsize, dpi)
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure
    scale = 1.0 / frame_rate if frame_rate else 1.0
    t_real = np.arange(real.shape[0]) * scale
    t_gen = (generated_start + np.arange(generated.shape[0])) * scale

    ax.axvspan(0.0, seed_length * scale, color="0.9", zorder=0, label="seed")
    ax.axvline(seed_length * scale, color="0.4", linewidth=1.0, linestyle=":", zorder=1)
    ax.plot(t_real, real.mean(axis=1), color="#1f77b4", linestyle="-", linewidth=1.5, label=labels[0])
    ax.plot(t_gen, generated.mean(axis=1), color="#d62728", linestyle="--", linewidth=1.5, label=labels[1])
    ax.set_xlabel("time (s)" if frame_rate else "time step")
    ax.set_ylabel(f"mean of the {real.shape[1]} features")
    ax.set_xlim(0.0, max(t_real[-1], t_gen[-1]))
    ax.legend(loc="best", fontsize="small", frameon=False)
    if title:
        ax.set_title(title)
    if path is not None:
        fig.savefig(os.fspath(path), dpi=dpi, bbox_inches="tight")
    return fig


def _check_series(x, name):
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must have shape (n_steps, n_features) with both > 0, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def render_mit_examples(
    mit_path, out_dir, *, sequence=2, start=60, n_filmstrip=8, filmstrip_step=4, gif_frames=90
):
    """Draw the MIT walking data: a filmstrip PNG and a short GIF.

    Parameters
    ----------
    mit_path : str or os.PathLike
        Path to Taylor's ``motion.mat``.
    out_dir : str or os.PathLike
        Folder for ``mit_filmstrip.png`` and ``mit_walk.gif`` (created if
        needed).
    sequence : int, default=2
        Which of the three sequences to draw (0-based).
    start : int, default=60
        First frame drawn.
    n_filmstrip : int, default=8
        Number of figures on the filmstrip.
    filmstrip_step : int, default=4
        Frames between filmstrip figures (8 x 4 frames is about one stride).
    gif_frames : int, default=90
        Length of the GIF in frames (3 s at 30 fps).

    Returns
    -------
    paths : dict
        ``{"filmstrip": ..., "gif": ...}``.
    """
    from scipy.io import loadmat

    from .kinematics import forward_kinematics

    _require_matplotlib()
    data = loadmat(os.fspath(mit_path), squeeze_me=True, struct_as_record=False)
    motions = np.atleast_1d(data["Motion"])
    if not 0 <= sequence < len(motions):
        raise ValueError(f"sequence must be in [0, {len(motions)}), got {sequence}")
    channels = np.asarray(motions[sequence], dtype=np.float64)
    skeleton = Skeleton.from_mit_tree(data["skel"].tree, channels)
    positions = forward_kinematics(skeleton, channels)

    os.makedirs(os.fspath(out_dir), exist_ok=True)
    strip = os.path.join(os.fspath(out_dir), "mit_filmstrip.png")
    gif = os.path.join(os.fspath(out_dir), "mit_walk.gif")
    frames = start + filmstrip_step * np.arange(n_filmstrip)
    plot_filmstrip(positions, skeleton, frames, strip, frame_rate=30.0,
                   title=f"MIT walking data, sequence {sequence + 1}")
    save_gif(positions, skeleton, gif, frame_rate=30.0, start=start, max_frames=gif_frames)
    return {"filmstrip": strip, "gif": gif}
