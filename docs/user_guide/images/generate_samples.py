"""Draw ``generate_samples_noise1.png``: three samples at ``noise_scale=1`` from one seed.

Run from this folder after training the model of ``skgru train`` on the MIT
walking file::

    skgru train path/to/motion.mat --out walk.skgru
    python generate_samples.py path/to/motion.mat walk.skgru

Each row is one sample of 2,000 frames after the file's first 50 frames,
drawn with another ``random_state``; the 8 figures of a row are spread
evenly over the 2,000 frames. It also prints the measures that the figure's
caption quotes, in the model's z-units: over frames 300-2,000, the median
std ratio to the real data on the non-root channels that move, the gait
period of the left knee, and the frames with a value beyond 10.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import skgru  # noqa: E402
from skgru.forecasting.metrics import (  # noqa: E402
    BLOW_UP,
    dominant_period,
    long_generation_stats,
)
from skgru.mocap import generate_motion, plot_filmstrip, read_motions  # noqa: E402

N_FRAMES, N_SHOWN, SEEDS, MEASURED_FROM = 2000, 8, (0, 1, 2), 300


def print_measures(model, motions):
    """The caption's measures of each sample, drawn as generate_motion draws it."""
    normalizer, network = model[0], model[-1]
    real = normalizer.transform([m.channels for m in motions])
    std = np.concatenate(real).std(axis=0)
    columns = np.asarray(normalizer.feature_columns_)
    # Columns 0-5 are the root; a channel that never moves has no ratio.
    measured = (columns >= 6) & (std > 1e-8)
    knee = 6 * motions[0].skeleton.names.index("lknee")
    gait = int(np.flatnonzero(measured & (columns >= knee) & (columns < knee + 3))[0])
    print(f"real gait: {dominant_period(real[-1][:, gait]):.1f} frames")
    gait_measured = int(measured[:gait].sum())
    seed = normalizer.transform([motions[0].channels])[0][:50]
    for random_state in SEEDS:
        new = network.sample(seed[None], N_FRAMES, noise_scale=1.0, random_state=random_state)[0]
        stats = long_generation_stats(
            new[:, measured], std[measured], gait_measured, window=(MEASURED_FROM, N_FRAMES)
        )
        beyond = int((np.abs(new) > BLOW_UP).any(axis=1).sum())
        print(
            f"random_state={random_state}: std ratio {stats['std_ratio_median']:.2f}, "
            f"gait {stats['gait_period']:.1f} frames, {beyond} frames beyond "
            f"{BLOW_UP:g}, largest {np.abs(new).max():.1f}"
        )


def main(mocap, model_file, out="generate_samples_noise1.png"):
    model = skgru.load(model_file)
    motions = read_motions([mocap], 30)
    print_measures(model, motions)
    seed = motions[0]
    shown = np.linspace(0, N_FRAMES - 1, N_SHOWN).astype(int)
    fig = plt.figure(figsize=(16, 7.2), dpi=80)
    for row, random_state in enumerate(SEEDS):
        motion = generate_motion(
            model, seed, N_FRAMES, seed_frames=50, noise_scale=1.0, random_state=random_state
        )
        panels = [
            fig.add_subplot(len(SEEDS), N_SHOWN, N_SHOWN * row + k + 1, projection="3d")
            for k in range(N_SHOWN)
        ]
        plot_filmstrip(
            motion.positions(),
            motion.skeleton,
            shown,
            view="3d",
            ax=panels,
            frame_rate=motion.frame_rate,
        )
        fig.text(
            0.005,
            0.92 - (row + 0.5) * 0.9 / len(SEEDS),
            f"random_state={random_state}",
            va="center",
            rotation=90,
        )
    fig.suptitle(
        "skgru generate --noise-scale 1 with skgru train's model (MIT walk): "
        "three samples of 2,000 frames from one seed"
    )
    fig.subplots_adjust(left=0.06, right=0.93, top=0.92, bottom=0.02, wspace=0.0, hspace=0.05)
    fig.savefig(out)


if __name__ == "__main__":
    main(*sys.argv[1:])
