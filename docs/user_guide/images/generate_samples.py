"""Draw ``generate_samples_noise1.png``: three samples at ``noise_scale=1`` from one seed.

Run from this folder after training the model of ``skgru train`` on the MIT
walking file::

    skgru train path/to/motion.mat --out walk.skgru
    python generate_samples.py path/to/motion.mat walk.skgru

Each row is one sample of 2,000 frames after the file's first 50 frames,
drawn with another ``random_state``; the 8 figures of a row are spread
evenly over the 2,000 frames.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import skgru  # noqa: E402
from skgru.mocap import generate_motion, plot_filmstrip, read_motions  # noqa: E402

N_FRAMES, N_SHOWN, SEEDS = 2000, 8, (0, 1, 2)


def main(mocap, model_file, out="generate_samples_noise1.png"):
    model = skgru.load(model_file)
    seed = read_motions([mocap], 30)[0]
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
