"""``skgru reproduce``: run every experiment, draw the figures, write the report."""

import os
import platform
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .._version import __version__
from ..datasets import load_mit_walking
from ..datasets._mit_walking import DEFAULT_URL, MIT_WALKING_SHA256
from . import figures, memory, motion, report

ENV_VAR = "SKGRU_MIT_WALKING"


def _cache_path():
    # sklearn's get_data_home would create the folder; a look-up must not.
    home = os.environ.get("SCIKIT_LEARN_DATA", os.path.join("~", "scikit_learn_data"))
    return Path(home).expanduser() / "mit_walking" / "motion.mat"


def candidate_paths():
    """Where the MIT walking file is looked for, in order, when none is given.

    The ``SKGRU_MIT_WALKING`` environment variable, then the cache that
    :func:`~skgru.datasets.fetch_mit_walking` downloads into
    (``~/scikit_learn_data/mit_walking/motion.mat``, or under
    ``$SCIKIT_LEARN_DATA``), then ``motion.mat`` in the current folder.
    """
    paths = []
    if os.environ.get(ENV_VAR):
        paths.append(Path(os.environ[ENV_VAR]).expanduser())
    paths += [_cache_path(), Path("motion.mat")]
    return paths


def find_mit_walking():
    """The first existing file of :func:`candidate_paths`, or None."""
    for path in candidate_paths():
        if path.is_file():
            return path
    return None


def how_to_get_the_file(searched):
    return (
        "The MIT walking file (motion.mat) was not found, so the motion experiment "
        f"was skipped. Looked in: {', '.join(str(p) for p in searched)}. It is the file "
        f"Graham Taylor published with his NIPS 2006 code, {DEFAULT_URL} (sha256 "
        f"{MIT_WALKING_SHA256}); that address may no longer answer. With a copy, run "
        f"`skgru reproduce --mocap /path/to/motion.mat` or set {ENV_VAR}; "
        "`skgru reproduce --download` tries to download it into the cache."
    )


class Progress:
    """Stage lines on stderr, and a bar over the fits of a stage."""

    def __init__(self, enabled=True, stream=None):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()

    def stage(self, text):
        if self.enabled:
            elapsed = time.perf_counter() - self.start
            print(f"[skgru reproduce {elapsed:6.0f} s] {text}", file=self.stream, flush=True)

    def bar(self, total, description):
        return tqdm(total=total, desc=description, unit="fit", file=self.stream, leave=False,
                    disable=not self.enabled or None)


def machine_info(n_jobs):
    import sklearn

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "sklearn": sklearn.__version__,
        "torch_threads": 1,
        "n_jobs": n_jobs,
    }


def _memory_stage(settings, out_dir, n_jobs, progress):
    progress.stage(f"memory task, the paper's setting: {len(settings.solvers)} optimisers x "
                   f"{len(settings.models)} models")
    n_paper = len(settings.solvers) * len(settings.models)
    with progress.bar(n_paper, "paper task") as bar:
        paper = memory.paper_task(settings, n_jobs=n_jobs, progress=bar)
    progress.stage(f"memory task, R² against the lag: lags {settings.sweep_lags}, seeds "
                   f"{settings.sweep_seeds}")
    with progress.bar(memory.n_fits(settings) - n_paper, "lag sweep") as bar:
        sweep = memory.lag_sweep(settings, n_jobs=n_jobs, progress=bar)
    figure_paths = {
        "figure4": figures.memory_figure(paper, out_dir / "figure4_memory.png"),
        "lag_sweep": figures.lag_sweep_figure(sweep, out_dir / "lag_sweep.png"),
    }
    results = {"paper_task": paper["scores"], "lag_sweep": sweep}
    results["finding"] = report.optimiser_finding(results)
    return results, figure_paths


def _motion_figures(results, settings, out_dir, progress):
    arrays = results.pop("arrays")
    seed = settings.seed_length
    rate = arrays["frame_rate"]
    n = settings.n_generate
    paths = {
        "figure6": figures.feature_means_figure(
            arrays["train_real"][: seed + n], arrays["train_generated"], seed,
            out_dir / "figure6_train_seed.png", frame_rate=rate,
            title=f"GRU: {n} frames generated after a 50-frame seed from the training part "
                  "(sequence 3, frames 0-49)"),
        "figure7": figures.feature_means_figure(
            arrays["test_real"], arrays["generated"]["gru"], seed,
            out_dir / "figure7_test_seed.png", frame_rate=rate,
            title=f"GRU: {n} frames generated after a 50-frame seed from the test part "
                  f"(the real test part ends after {arrays['test_real'].shape[0]} frames)"),
    }
    positions = figures.generated_positions(arrays["generated"]["gru"], arrays["protocol"],
                                            arrays["skeleton"])
    paths["filmstrip"] = figures.filmstrip_figure(
        positions, arrays["skeleton"], settings.filmstrip_frames, out_dir / "filmstrip.png",
        frame_rate=rate, title="GRU: generated frames (time after the 50-frame seed)")
    progress.stage(f"drawing the GIF of {positions.shape[0]} generated frames")
    paths["gif"] = figures.walking_gif(positions, arrays["skeleton"],
                                       out_dir / "generated_walk.gif", frame_rate=rate,
                                       step=settings.gif_step)
    return paths


def reproduce(mocap=None, out_dir="skgru-report", *, quick=False, n_jobs=1, progress=True):
    """Run the reproduction and write ``out_dir/report.md`` and ``report.json``.

    Parameters
    ----------
    mocap : str, path-like or None, default=None
        The MIT walking ``motion.mat``. None looks in :func:`candidate_paths`;
        when no file is found the motion experiment is skipped and the report
        says how to get the file.
    out_dir : str or path-like, default="skgru-report"
        Folder for the report and the figures (created if needed).
    quick : bool, default=False
        Small sizes that exercise every stage in well under two minutes; the
        numbers are not the reported ones.
    n_jobs : int, default=1
        Processes for the memory task's independent fits (each uses one
        torch thread).
    progress : bool, default=True
        Print stage lines and progress bars on stderr.

    Returns
    -------
    report : dict
        The numbers written to report.json.
    """
    try:
        import matplotlib  # noqa: F401
        import PIL  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            "skgru reproduce draws figures, which needs matplotlib and pillow, optional "
            "dependencies: pip install skgru[plot]"
        ) from exc
    start = time.perf_counter()
    say = Progress(progress)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    memory_settings = memory.MemorySettings.quick() if quick else memory.MemorySettings()
    motion_settings = motion.MotionSettings.quick() if quick else motion.MotionSettings()
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        if mocap is None:
            searched = candidate_paths()
            mocap = find_mit_walking()
        else:
            searched = [Path(mocap)]
        memory_results, figure_paths = _memory_stage(memory_settings, out_dir, n_jobs, say)
        motion_results, motion_data = None, {"found": False, "path": None,
                                             "how_to_get": how_to_get_the_file(searched)}
        if mocap is not None:
            say.stage(f"motion: loading {mocap}")
            walking = load_mit_walking(mocap)
            motion_data = {"found": True, "path": str(mocap), "how_to_get": None}
            motion_results = motion.run(walking, motion_settings, stage=say.stage,
                                        verbose=progress and sys.stderr.isatty())
            say.stage("motion: figures 6 and 7, filmstrip")
            figure_paths.update(_motion_figures(motion_results, motion_settings, out_dir, say))
        else:
            say.stage(motion_data["how_to_get"])
    finally:
        torch.set_num_threads(previous_threads)

    result = {
        "schema_version": report.SCHEMA_VERSION,
        "skgru_version": __version__,
        "quick": bool(quick),
        "wall_time_s": time.perf_counter() - start,
        "machine": machine_info(n_jobs),
        "settings": {"memory": asdict(memory_settings), "motion": asdict(motion_settings)},
        "memory": memory_results,
        "motion_data": motion_data,
        "motion": motion_results,
        "targets": report.evaluate_targets(memory_results, motion_results),
        "figures": {key: os.path.basename(path) for key, path in figure_paths.items()},
    }
    md_path, json_path = report.write(result, out_dir)
    say.stage(f"wrote {md_path} and {json_path} in {result['wall_time_s']:.0f} s")
    return result
