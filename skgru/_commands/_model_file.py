"""What a motion model file of ``skgru train`` keeps beside the model, for ``skgru generate``."""

import os

import numpy as np

from ..mocap import Motion, Skeleton
from ._options import CommandError

MODEL_KIND = "skgru motion model"


def model_metadata(motions, frame_rate, paths):
    """What ``generate`` needs besides the fitted model, as plain JSON values."""
    first = motions[0]
    skeleton = first.skeleton
    return {
        "kind": MODEL_KIND,
        "skeleton": skeleton.to_dict(),
        "frame_rate": float(frame_rate),
        "channels": skeleton.channel_names(),
        "layout": "6 channels per joint: exponential-map rotation, then offset; "
        "absolute root, z up",
        "units": skeleton.units,
        "rotation_orders": list(first.rotation_orders),
        "channel_specs": [list(spec) for spec in first.channel_specs],
        "up_axis": first.up_axis,
        "end_sites": {str(k): [float(x) for x in v] for k, v in first.end_sites.items()},
        "sources": [os.fspath(p) for p in paths],
        "n_frames": int(sum(m.n_frames for m in motions)),
    }


def training_motion(metadata):
    """The skeleton and layout the model was trained on, as an empty Motion."""
    if metadata.get("kind") != MODEL_KIND or "skeleton" not in metadata:
        raise CommandError(
            "the model file has no motion metadata (skeleton, frame rate); make it with skgru train"
        )
    skeleton = Skeleton.from_dict(metadata["skeleton"])
    end_sites = {int(k): np.asarray(v, dtype=np.float64) for k, v in metadata["end_sites"].items()}
    specs = tuple(tuple(spec) for spec in metadata["channel_specs"])
    return Motion(
        skeleton,
        np.zeros((1, skeleton.n_channels)),
        1.0 / metadata["frame_rate"],
        specs,
        end_sites,
        metadata["up_axis"],
    )
