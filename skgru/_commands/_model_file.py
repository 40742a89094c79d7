"""What a motion model file of ``skgru train`` keeps beside the model, for ``skgru generate``."""

import os

from ..mocap.model_metadata import motion_metadata


def model_metadata(motions, frame_rate, paths, *, amc_frame_rate=None):
    """What ``generate`` needs besides the fitted model, as plain JSON values.

    Beside :func:`~skgru.mocap.motion_metadata`, the files trained on, their
    frames, and the frame rate that ``.amc`` files were read at (which
    ``generate`` reads an ``.amc`` seed at by default).
    """
    metadata = motion_metadata(motions[0], frame_rate)
    metadata["sources"] = [os.fspath(p) for p in paths]
    metadata["n_frames"] = int(sum(m.n_frames for m in motions))
    if amc_frame_rate is not None:
        metadata["amc_frame_rate"] = float(amc_frame_rate)
    return metadata
