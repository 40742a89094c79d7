"""``skgru reproduce``: the command, its report, and the protocol's metrics."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skgru.cli import main
from skgru.reproduce import metrics, report
from skgru.reproduce.baselines import RidgeAR, ZeroVelocity
from skgru.reproduce.runner import candidate_paths, find_mit_walking

PIL = pytest.importorskip("PIL.Image")
pytest.importorskip("matplotlib")

TOP_KEYS = {"schema_version", "skgru_version", "quick", "wall_time_s", "machine", "settings",
            "memory", "motion_data", "motion", "targets", "figures"}
MOTION_MODELS = {"zero_velocity", "ridge_ar", "gru", "tanh"}
MEMORY_MODELS = {"gru_reset_after", "gru_reset_before", "tanh"}


def _numbers(value, where="report"):
    """Every number in a JSON tree, with where it sits."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{where}[{i}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield where, value


def _check_report(out, with_motion):
    data = json.loads((out / "report.json").read_text())
    assert set(data) == TOP_KEYS
    assert data["quick"] is True
    for where, number in _numbers(data):
        assert math.isfinite(number), where
    assert set(data["targets"]) == set(report.TARGETS)
    for key, target in data["targets"].items():
        assert target["status"] in {"met", "missed"} if (with_motion or key.startswith("memory"))\
            else target["status"] == "not run", key
    memory = data["memory"]
    for solver in ("adam", "sgd"):
        assert set(memory["paper_task"][solver]) == MEMORY_MODELS
        for scores in memory["paper_task"][solver].values():
            assert -1e6 < scores["heldout_r2"] <= 1.0 and scores["n_iter"] >= 1
        for by_lag in memory["lag_sweep"][solver].values():
            assert set(by_lag) == {"5", "10"}
            assert all(len(v["values"]) == 1 for v in by_lag.values())
    assert memory["finding"]
    text = (out / "report.md").read_text()
    assert "## Quality targets" in text and "## Memory task" in text
    for name in data["figures"].values():
        path = out / name
        assert path.is_file(), name
        with PIL.open(path) as image:
            image.load()
            assert image.size[0] > 50 and image.size[1] > 50
    return data, text


def test_quick_run_with_the_mit_file(mit_path, tmp_path, capsys):
    out = tmp_path / "report"
    status = main(["reproduce", "--quick", "--mocap", str(mit_path), "--out", str(out),
                   "--jobs", "1"])
    assert status == 0
    captured = capsys.readouterr()
    assert "Report:" in captured.out
    assert "memory task" in captured.err and "motion" in captured.err  # stage lines
    data, text = _check_report(out, with_motion=True)
    assert set(data["figures"]) == {"figure4", "lag_sweep", "figure6", "figure7",
                                    "filmstrip", "gif"}
    motion = data["motion"]
    assert set(motion["models"]) == MOTION_MODELS
    for model in motion["models"].values():
        assert set(model["rollout_mse"]) == {"h1", "h5", "h10", "h25", "mean_1_25"}
        assert len(model["rollout_curve"]) == 25
        assert {"std_ratio_median", "gait_period", "blow_up", "max_abs"} <= set(model["long"])
    # A repeated frame has no rhythm: its period is undefined, written as null.
    assert motion["models"]["zero_velocity"]["long"]["gait_period"] is None
    assert motion["models"]["zero_velocity"]["long"]["std_ratio_median"] == pytest.approx(
        0, abs=1e-12)
    with PIL.open(out / data["figures"]["gif"]) as gif:
        assert gif.n_frames == 15  # 150 generated frames, every 10th
    assert "ridge AR" in text and "figure6_train_seed.png" in text


def test_quick_run_without_the_file_still_does_the_memory_task(tmp_path):
    env = dict(os.environ, SCIKIT_LEARN_DATA=str(tmp_path / "no-cache"), MPLBACKEND="Agg")
    env.pop("SKGRU_MIT_WALKING", None)
    work = tmp_path / "cwd"
    work.mkdir()
    proc = subprocess.run(
        [sys.executable, "-m", "skgru", "reproduce", "--quick", "--out", "out", "--jobs", "1"],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "motion.mat" in proc.stderr and "--mocap" in proc.stderr
    data, text = _check_report(work / "out", with_motion=False)
    assert data["motion"] is None and data["motion_data"]["found"] is False
    assert "--mocap" in text and "was not found" in text
    assert set(data["figures"]) == {"figure4", "lag_sweep"}
    assert data["machine"]["n_jobs"] == 1


def test_help_texts(capsys):
    for argv in (["--help"], ["reproduce", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "reproduce" in text and "--mocap" in text and "SKGRU_MIT_WALKING" in text


def test_a_missing_mocap_path_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--mocap", str(tmp_path / "nope.mat"), "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "no such file" in capsys.readouterr().err


def test_the_file_is_looked_for_in_order(tmp_path, monkeypatch):
    cache = tmp_path / "data"
    monkeypatch.setenv("SCIKIT_LEARN_DATA", str(cache))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SKGRU_MIT_WALKING", raising=False)
    assert find_mit_walking() is None
    assert not cache.exists()  # looking up creates nothing
    (tmp_path / "motion.mat").write_bytes(b"x")
    assert find_mit_walking() == Path("motion.mat")
    (cache / "mit_walking").mkdir(parents=True)
    (cache / "mit_walking" / "motion.mat").write_bytes(b"x")
    assert find_mit_walking() == cache / "mit_walking" / "motion.mat"
    env_file = tmp_path / "elsewhere.mat"
    env_file.write_bytes(b"x")
    monkeypatch.setenv("SKGRU_MIT_WALKING", str(env_file))
    assert find_mit_walking() == env_file
    assert candidate_paths()[0] == env_file


# --------------------------------------------------------------- metrics


def _rotation_walk(n_frames=300, period=33.5, d=4):
    """Frames of a linear system with a known period: x_{t+1} = A x_t."""
    angle = 2 * np.pi / period
    c, s = np.cos(angle), np.sin(angle)
    A = np.zeros((d, d))
    A[:2, :2] = [[c, -s], [s, c]]
    A[2:, 2:] = 0.5 * np.eye(d - 2)
    frames = np.empty((n_frames, d))
    frames[0] = [1.0, 0.0, 1.0, -1.0][:d]
    for t in range(1, n_frames):
        frames[t] = A @ frames[t - 1]
    return A, frames


class _TrueDynamics:
    def __init__(self, A):
        self.A = A

    def next_step(self, frames):
        return frames @ self.A.T

    def rollout(self, seeds, n_steps):
        frame, out = seeds[:, -1], []
        for _ in range(n_steps):
            frame = frame @ self.A.T
            out.append(frame)
        return np.stack(out, axis=1)


def test_a_perfect_model_scores_zero_and_a_wrong_one_does_not():
    A, frames = _rotation_walk()
    truth = _TrueDynamics(A)
    assert metrics.teacher_forced_mse(truth.next_step, frames) == pytest.approx(0, abs=1e-25)
    np.testing.assert_allclose(metrics.rollout_mse(truth.rollout, frames), 0, atol=1e-25)
    # A model one step late (the zero-velocity baseline) is scored as wrong, by
    # exactly the mean squared step from frame t - 1 to t.
    steps = np.diff(frames, axis=0)[metrics.CONTEXT - 1:]
    assert metrics.teacher_forced_mse(ZeroVelocity().next_step, frames) == pytest.approx(
        np.mean(steps**2), rel=1e-12)
    assert metrics.rollout_mse(ZeroVelocity().rollout, frames)[-1] > 0.01
    # A ridge AR(1) with a tiny penalty recovers the dynamics.
    ar = RidgeAR(1, 1e-10).fit([frames[:150]])
    assert metrics.teacher_forced_mse(ar.next_step, frames[150:]) < 1e-12
    assert metrics.rollout_mse(ar.rollout, frames[150:]).max() < 1e-10


def test_rollout_windows_follow_the_protocol():
    frames = np.arange(626 * 2, dtype=float).reshape(626, 2)
    seeds, truth = metrics.rollout_windows(frames)
    assert seeds.shape == (552, 50, 2) and truth.shape == (552, 25, 2)
    np.testing.assert_array_equal(seeds[0], frames[:50])
    np.testing.assert_array_equal(truth[-1], frames[-25:])
    np.testing.assert_array_equal(seeds[1, -1], truth[0, 0])


@pytest.mark.parametrize("period", [16.0, 33.5, 47.25])
def test_gait_period_of_a_sine(period):
    t = np.arange(700)
    rng = np.random.default_rng(0)
    # A harmonic and noise, as a knee angle has: the stride still dominates.
    signal = np.sin(2 * np.pi * t / period) + 0.4 * np.sin(4 * np.pi * t / period + 1.0)
    assert metrics.dominant_period(signal + 0.1 * rng.normal(size=t.size)) == pytest.approx(
        period, abs=0.25)


def test_gait_period_of_a_still_signal_is_undefined():
    assert math.isnan(metrics.dominant_period(np.full(700, 0.3)))
    assert math.isnan(metrics.dominant_period(np.random.default_rng(0).normal(size=700)))


def test_long_generation_stats():
    _, frames = _rotation_walk(1000, d=2)
    stats = metrics.long_generation_stats(frames, frames.std(axis=0), 0, window=(0, 1000))
    assert stats["std_ratio_median"] == pytest.approx(1.0)
    assert stats["gait_period"] == pytest.approx(33.5, abs=0.1)
    assert stats["blow_up"] is False
    frames[500, 1] = -10.5
    assert metrics.long_generation_stats(frames, np.ones(2), 0)["blow_up"] is True
    frames[600, 0] = np.nan
    broken = metrics.long_generation_stats(frames, np.ones(2), 0)
    assert broken["blow_up"] is True and math.isnan(broken["gait_period"])


def test_baselines_match_the_protocols_anchors(mit_path):
    from skgru.datasets import load_mit_walking
    from skgru.reproduce.motion import protocol_data

    data = protocol_data(load_mit_walking(mit_path))
    assert data.test.shape == (626, 49) and sum(len(s) for s in data.train) == 3200
    anchors = {
        ZeroVelocity(): (0.088, 0.085, 1.032, 2.093, 2.213, 1.937),
        RidgeAR(3, 1.0).fit(data.train): (0.052, 0.048, 0.326, 0.490, 0.658, 0.470),
    }
    for model, expected in anchors.items():
        curve = metrics.rollout_mse(model.rollout, data.test)
        ours = (metrics.teacher_forced_mse(model.next_step, data.test), curve[0], curve[4],
                curve[9], curve[24], curve.mean())
        np.testing.assert_allclose(ours, expected, atol=0.0006, err_msg=model.name)


def test_targets_are_marked_met_or_missed_at_their_thresholds():
    paper = {"adam": {"gru_reset_after": {"heldout_r2": 0.99},
                      "gru_reset_before": {"heldout_r2": 0.9899}}}
    long = {"std_ratio_median": 1.3, "gait_period": 36.9, "blow_up": False}
    motion = {"models": {"gru": {"next_step_mse": 0.042, "rollout_mse": {"h25": 0.5101},
                                 "long": long}}}
    targets = report.evaluate_targets({"paper_task": paper}, motion)
    status = {k: v["status"] for k, v in targets.items()}
    assert status == {
        "memory_gru_reset_after_heldout_r2": "met",
        "memory_gru_reset_before_heldout_r2": "missed",
        "motion_next_step_mse": "met",
        "motion_rollout_h25_mse": "missed",
        "motion_long_std_ratio": "met",
        "motion_long_gait_period": "missed",
        "motion_long_no_blow_up": "met",
    }
    long["gait_period"] = float("nan")
    assert report.evaluate_targets({"paper_task": paper}, motion)[
        "motion_long_gait_period"]["status"] == "missed"
    assert report.evaluate_targets({"paper_task": paper}, None)[
        "motion_next_step_mse"]["status"] == "not run"


def test_parallel_fits_give_the_same_numbers():
    from skgru.reproduce import memory

    settings = memory.MemorySettings(n_sequences=8, max_iter=2, models=("tanh", "gru_reset_after"))
    tasks = [dict(model=m, solver="adam", settings=settings, lags=(3, 5), n_timesteps=12,
                  train_seed=0, heldout_seed=1) for m in settings.models]
    assert memory._run(tasks, 2, None) == memory._run(tasks, 1, None)


def test_without_matplotlib_the_command_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["reproduce", "--quick", "--out", str(tmp_path), "--quiet"]) == 1
    assert "pip install skgru[plot]" in capsys.readouterr().err
    assert not (tmp_path / "report.json").exists()
