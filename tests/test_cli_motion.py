"""Tests of ``skgru train`` and ``skgru generate`` on files the tests write."""

import dataclasses
import re
import warnings

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning

from skgru import load
from skgru._commands._options import parse_param
from skgru.cli import main
from skgru.mocap import (
    Skeleton,
    generate_motion,
    motion_from_metadata,
    read_bvh,
    read_motions,
    write_bvh,
)
from skgru.persistence import read_metadata

TINY = [
    "--param",
    "max_iter=3",
    "--param",
    "hidden_size=4",
    "--param",
    "window_length=20",
    "--param",
    "rollout_steps=2",
    "--quiet",
]


def _walk(n_frames, frame_rate, seed=0):
    """A small walking figure: 9 joints, legs swinging, moving forward while turning."""
    names = ["hips", "lhip", "lknee", "lankle", "rhip", "rknee", "rankle", "spine", "head"]
    parents = [-1, 0, 1, 2, 0, 4, 5, 0, 7]
    offsets = [
        [0, 0, 0],
        [0, 9, 0],
        [0, 0, -40],
        [0, 0, -38],
        [0, -9, 0],
        [0, 0, -40],
        [0, 0, -38],
        [0, 0, 20],
        [0, 0, 30],
    ]
    skeleton = Skeleton(names, parents, offsets)
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / frame_rate
    cycle = 2 * np.pi * t / 1.1
    channels = skeleton.rest_channels(n_frames)
    channels[:, 2] = 0.1 * t  # turning slowly about the vertical
    channels[:, 3] = 120.0 * t
    channels[:, 5] = 87.0 + np.cos(2 * cycle)
    for hip, knee, shift in ((1, 2, 0.0), (4, 5, np.pi)):
        channels[:, 6 * hip + 1] = -0.45 * np.sin(cycle + shift)
        channels[:, 6 * knee + 1] = 0.7 * np.maximum(0.0, np.sin(cycle + shift + 1.2))
    channels[:, [7, 13]] += 0.01 * rng.normal(size=(n_frames, 2))
    return skeleton, channels


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    skeleton, channels = _walk(241, 120.0)  # 2 s at 120 fps
    walk = folder / "walk.bvh"
    write_bvh(walk, skeleton, channels, 120.0, ground_invariant=False)
    model = folder / "walk.skgru"
    assert main(["train", str(walk), "--out", str(model), "--units", "cm", *TINY]) == 0
    return folder, walk, model


def test_train_saves_the_model_and_what_generate_needs(trained):
    _, walk, model = trained
    metadata = read_metadata(model)
    source = read_bvh(walk)
    skeleton = Skeleton.from_dict(metadata["skeleton"])
    assert skeleton.names == source.skeleton.names
    np.testing.assert_allclose(skeleton.offsets, source.skeleton.offsets)
    assert skeleton.units == metadata["units"] == "cm"
    assert metadata["frame_rate"] == 30.0
    assert metadata["channels"] == source.skeleton.channel_names()
    # 241 frames at 120 fps are 61 frames at 30 fps
    assert metadata["n_frames"] == 61
    fitted = load(model)
    assert fitted[-1].hidden_size == 4 and fitted[-1].n_iter_ == 3
    assert fitted[0].root_transform is True


def test_generate_bvh_reads_back_with_the_training_skeleton(trained):
    folder, walk, model = trained
    out = folder / "new.bvh"
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "17",
                "--out",
                str(out),
                "--seed-frames",
                "20",
            ]
        )
        == 0
    )
    back = read_bvh(out)
    training = Skeleton.from_dict(read_metadata(model)["skeleton"])
    assert back.skeleton.names == training.names
    np.testing.assert_array_equal(back.skeleton.parents, training.parents)
    np.testing.assert_allclose(back.skeleton.offsets, training.offsets, atol=1e-6)
    assert back.n_frames == 17 and back.frame_rate == pytest.approx(30.0)
    assert np.all(np.isfinite(back.positions()))
    # generation continues from where the seed is: the first new frame is near
    # the seed's frame 20 at 30 fps (frame 80 at 120 fps), not at the origin
    seed_root = read_bvh(walk).positions()[80, 0]
    assert np.linalg.norm(back.positions()[0, 0, :2] - seed_root[:2]) < 20.0


def test_generate_is_reproducible_with_noise(trained):
    folder, walk, model = trained
    runs = []
    for k in range(2):
        out = folder / f"noisy{k}.npy"
        assert (
            main(
                [
                    "generate",
                    str(model),
                    "--seed",
                    str(walk),
                    "--frames",
                    "9",
                    "--out",
                    str(out),
                    "--seed-frames",
                    "20",
                    "--noise-scale",
                    "1.0",
                    "--random-state",
                    "3",
                ]
            )
            == 0
        )
        runs.append(np.load(out))
    assert runs[0].shape == (9, 54)
    np.testing.assert_array_equal(runs[0], runs[1])
    quiet = folder / "quiet.npy"
    main(
        [
            "generate",
            str(model),
            "--seed",
            str(walk),
            "--frames",
            "9",
            "--out",
            str(quiet),
            "--seed-frames",
            "20",
        ]
    )
    assert np.abs(np.load(quiet) - runs[0]).max() > 0


def test_generate_draws_correlated_noise_as_generate_motion_does(trained, capsys):
    folder, walk, model = trained
    out = folder / "correlated.npy"
    argv = ["generate", str(model), "--seed", str(walk), "--frames", "9", "--out", str(out)]
    argv.append("--overwrite")  # each run replaces the last
    argv += ["--seed-frames", "20", "--noise-scale", "1", "--random-state", "3"]
    assert main([*argv, "--noise-correlation", "fitted"]) == 0
    fitted = load(model)
    trained_motion = motion_from_metadata(read_metadata(model))
    read = read_motions([walk], trained_motion.frame_rate)[0]
    seed = dataclasses.replace(trained_motion, channels=read.channels)
    expected = generate_motion(
        fitted, seed, 9, seed_frames=20, noise_scale=1.0, noise_correlation="fitted", random_state=3
    )
    np.testing.assert_allclose(np.load(out), expected.channels, atol=1e-9)
    assert main(argv) == 0
    assert np.abs(np.load(out) - expected.channels).max() > 0
    with pytest.raises(SystemExit):
        main([*argv, "--noise-correlation", "1.5"])
    assert "--noise-correlation: must be a number in [-1, 1] or 'fitted'" in capsys.readouterr().err


def test_a_model_with_an_error_model_trains_and_generates_from_the_command(trained, capsys):
    folder, walk, _ = trained
    model = folder / "ar1.skgru"
    argv = ["train", str(walk), "--out", str(model), *TINY, "--param", "error_model='ar1'"]
    assert main(argv) == 0
    assert load(model)[-1].error_model == "ar1"
    out = folder / "ar1.npy"
    argv = ["generate", str(model), "--seed", str(walk), "--frames", "9", "--out", str(out)]
    argv.append("--overwrite")  # each run replaces the last
    argv += ["--seed-frames", "20", "--noise-scale", "1", "--random-state", "3"]
    assert main(argv) == 0
    assert np.load(out).shape == (9, 54)
    # Its distribution carries the errors over already: one line, no traceback.
    assert main([*argv, "--noise-correlation", "fitted"]) == 1
    assert "noise_correlation must be 0 for a model with error_model='ar1'" in (
        capsys.readouterr().err
    )
    # --error-model replaces the model's own for this generation only.
    fitted = load(model)
    trained_motion = motion_from_metadata(read_metadata(model))
    read = read_motions([walk], trained_motion.frame_rate)[0]
    seed = dataclasses.replace(trained_motion, channels=read.channels)
    generated = {}
    for error_model in ("independent", "ar1", "auto"):
        assert main([*argv, "--error-model", error_model]) == 0
        fitted[-1].set_params(error_model=error_model)
        expected = generate_motion(fitted, seed, 9, seed_frames=20, noise_scale=1.0, random_state=3)
        np.testing.assert_allclose(np.load(out), expected.channels, atol=1e-9)
        generated[error_model] = expected.channels
    assert np.abs(generated["ar1"] - generated["independent"]).max() > 0
    # skgru train's networks are Gaussian, for which "auto" keeps independent errors.
    np.testing.assert_array_equal(generated["auto"], generated["independent"])
    assert load(model)[-1].error_model == "ar1"


def test_generate_error_model_auto_takes_the_error_model_for_point_predictions(trained):
    folder, walk, _ = trained
    model = folder / "huber.skgru"
    point = ["--param", "loss='huber'", "--param", "rollout_noise_scale=0.0"]
    assert main(["train", str(walk), "--out", str(model), *TINY, *point]) == 0
    assert load(model)[-1].error_model == "independent"  # as skgru train's recipe sets it
    out = folder / "huber.npy"
    argv = ["generate", str(model), "--seed", str(walk), "--frames", "9", "--out", str(out)]
    argv += ["--overwrite", "--seed-frames", "20"]
    generated = {}
    for error_model in ("independent", "ar1", "auto"):
        assert main([*argv, "--error-model", error_model]) == 0
        generated[error_model] = np.load(out)
    np.testing.assert_array_equal(generated["auto"], generated["ar1"])
    assert np.abs(generated["ar1"] - generated["independent"]).max() > 0


def test_generate_sets_the_error_model_of_every_network_of_an_ensemble():
    from skgru._commands.generate import _set_error_model
    from skgru.recipes import make_motion_pipeline

    walks = np.random.default_rng(0).normal(size=(3, 30, 4)).cumsum(axis=1)
    model = make_motion_pipeline(n_estimators=2, hidden_size=4, max_iter=2, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(walks)
    assert [n.error_model for n in model[-1].estimators_] == ["independent", "independent"]
    _set_error_model(model, "ar1")
    assert [n.error_model for n in model[-1].estimators_] == ["ar1", "ar1"]


@pytest.mark.parametrize("suffix, view", [(".gif", "3d"), (".png", "side"), (".png", "3d")])
def test_generate_drawings(trained, suffix, view):
    Image = pytest.importorskip("PIL.Image")
    folder, walk, model = trained
    out = folder / f"new_{view}{suffix}"
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "6",
                "--out",
                str(out),
                "--seed-frames",
                "20",
                "--view",
                view,
            ]
        )
        == 0
    )
    with Image.open(out) as image:
        assert min(image.size) > 50
        assert getattr(image, "n_frames", 1) == (6 if suffix == ".gif" else 1)
        assert np.asarray(image.convert("RGB")).std() > 0


def test_train_on_asf_amc_beside_each_other(tmp_path):
    asf = tmp_path / "07.asf"
    asf.write_text(
        ":units\n  length 1\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n"
        ":bonedata\n  begin\n    name lfemur\n    direction 0 -1 0\n    length 40\n"
        "    axis 0 0 0 XYZ\n    dof rx\n  end\n  begin\n    name rfemur\n    direction 0 -1 0\n"
        "    length 40\n    axis 0 0 0 XYZ\n    dof rx\n  end\n"
        ":hierarchy\n  begin\n    root lfemur rfemur\n  end\n"
    )
    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for frame in range(1, 121):
        swing = 30 * np.sin(frame / 10)
        lines += [
            str(frame),
            f"root 0 90 {frame * 0.5} 0 0 0",
            f"lfemur {swing}",
            f"rfemur {-swing}",
        ]
    (tmp_path / "07_01.amc").write_text("\n".join(lines) + "\n")
    model = tmp_path / "amc.skgru"
    assert main(["train", str(tmp_path / "07_01.amc"), "--out", str(model), *TINY]) == 0
    metadata = read_metadata(model)
    assert metadata["skeleton"]["names"] == ["root", "lfemur", "lfemur_end", "rfemur", "rfemur_end"]
    assert metadata["n_frames"] == 30  # 120 frames at 120 fps, 30 at 30 fps
    assert metadata["amc_frame_rate"] == 120.0  # an .amc seed is read at it again
    out = tmp_path / "new.bvh"
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(tmp_path / "07_01.amc"),
                "--frames",
                "5",
                "--out",
                str(out),
                "--seed-frames",
                "10",
            ]
        )
        == 0
    )
    assert read_bvh(out).n_frames == 5


def test_train_on_the_mit_file(mit_path, tmp_path):
    model = tmp_path / "mit.skgru"
    args = ["train", str(mit_path), "--out", str(model), *TINY, "--param", "max_iter=1"]
    assert main(args) == 0
    metadata = read_metadata(model)
    assert metadata["units"] == "mm" and metadata["n_frames"] == 3826
    assert len(metadata["channels"]) == 108


def test_parse_param():
    assert parse_param("max_iter=3") == ("max_iter", 3)
    assert parse_param("alpha=1e-3") == ("alpha", 0.001)
    assert parse_param("solver=sgd") == ("solver", "sgd")
    assert parse_param("early_stopping=true") == ("early_stopping", True)
    assert parse_param("window_stride=None") == ("window_stride", None)
    assert parse_param("normalizer__drop_constant=False") == ("normalizer__drop_constant", False)


def test_errors_are_one_line_messages(trained, tmp_path, capsys):
    folder, walk, model = trained
    cases = [
        (["train", str(walk), "--out", str(tmp_path / "m"), "--param", "max_iter"], "NAME=VALUE"),
        (
            ["train", str(walk), "--out", str(tmp_path / "m"), "--param", "wings=2"],
            "--param wings: GRUSequenceRegressor has no such parameter (it has alpha, ",
        ),
        (
            ["train", str(walk), "--out", str(tmp_path / "m"), "--param", "normalizer__wings=2"],
            "--param normalizer__wings: not a parameter of the pipeline's steps",
        ),
        (["train", str(tmp_path), "--out", str(tmp_path / "m")], "a folder, not a motion file"),
        (["train", str(tmp_path / "walk.txt"), "--out", str(tmp_path / "m")], "extension"),
        (["train", str(tmp_path / "none.bvh"), "--out", str(tmp_path / "m")], "no such file"),
        (
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "3",
                "--out",
                str(tmp_path / "x.mp4"),
            ],
            "extension",
        ),
        (
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "3",
                "--out",
                str(tmp_path / "x.bvh"),
                "--seed-frames",
                "500",
            ],
            "fewer than --seed-frames",
        ),
    ]
    (tmp_path / "walk.txt").write_text("")
    for argv, what in cases:
        assert main(argv) == 1, argv
        err = capsys.readouterr().err
        assert what in err and "Traceback" not in err
        assert err.startswith(f"skgru {argv[0]}: ")

    # a seed of another skeleton
    other_skeleton = Skeleton(["a", "b"], [-1, 0], [[0, 0, 0], [0, 0, -1]])
    other = tmp_path / "other.bvh"
    write_bvh(other, other_skeleton, other_skeleton.rest_channels(80), 30.0, ground_invariant=False)
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(other),
                "--frames",
                "3",
                "--out",
                str(tmp_path / "x.bvh"),
            ]
        )
        == 1
    )
    assert "not the one the model was trained on" in capsys.readouterr().err
    # a malformed seed names its file and line
    bad = tmp_path / "bad.bvh"
    bad.write_text(walk.read_text().replace("Frames: 241", "Frames: 240"))
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(bad),
                "--frames",
                "3",
                "--out",
                str(tmp_path / "x.bvh"),
            ]
        )
        == 1
    )
    assert "bad.bvh, line" in capsys.readouterr().err
    # a file of one frame, which has no step to learn or to start the root from
    one = tmp_path / "one.bvh"
    write_bvh(one, *_walk(1, 30.0), 30.0, ground_invariant=False)
    argv = ["train", str(one), "--out", str(tmp_path / "m.skgru"), *TINY]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"{one}: it has 1 frame(s) at 30 fps, fewer than the 2 needed" in err
    argv = ["generate", str(model), "--seed", str(one), "--seed-frames", "1", "--frames", "3"]
    assert main([*argv, "--out", str(tmp_path / "x.bvh")]) == 1
    assert "the seed has 1 frame" in capsys.readouterr().err


def test_generate_motion_in_python(trained):
    import dataclasses

    from skgru.mocap import generate_motion, resample

    _, walk, model_path = trained
    model = load(model_path)
    seed = resample(read_bvh(walk), 30.0)
    new = generate_motion(model, seed, 7, seed_frames=20, include_seed=True)
    assert new.n_frames == 27 and new.skeleton is seed.skeleton
    # the seed part is the seed as the model reconstructs it
    np.testing.assert_allclose(new.positions()[:20], seed.positions()[:20], atol=1e-6)
    alone = generate_motion(model, seed, 7, seed_frames=20)
    np.testing.assert_allclose(alone.channels, new.channels[20:], atol=1e-9)
    with pytest.raises(ValueError, match="fewer than seed_frames=99"):
        generate_motion(
            model, dataclasses.replace(seed, channels=seed.channels[:30]), 3, seed_frames=99
        )
    narrow = dataclasses.replace(seed, channels=seed.channels[:, :48])
    with pytest.raises(ValueError, match="48 channels but the model was trained on 54"):
        generate_motion(model, narrow, 3, seed_frames=20)
    with pytest.raises(TypeError, match="fitted Pipeline"):
        generate_motion(model[-1], seed, 3)
    with pytest.raises(ValueError, match="'n_frames' parameter"):
        generate_motion(model, seed, 0)


# --------------------------------------------------------------------------
# generate --out PAGE.html, and --compare


def _html_motions(path):
    """The labels and positions that a viewer page of save_html carries."""
    import base64
    import json
    import re

    text = path.read_text(encoding="utf-8")
    found = re.search(
        r'<script type="application/json" id="skgru-motion-data">(.*?)</script>', text, re.S
    )
    data = json.loads(found.group(1))
    return data, [
        (
            m["label"],
            np.frombuffer(base64.b64decode(m["positions"]), dtype="<f4").reshape(
                m["nFrames"], -1, 3
            ),
        )
        for m in data["motions"]
    ]


def test_generate_html_page(trained):
    folder, walk, model = trained
    out, npy = folder / "new.html", folder / "same.npy"
    for target in (out, npy):
        assert (
            main(
                [
                    "generate",
                    str(model),
                    "--seed",
                    str(walk),
                    "--frames",
                    "6",
                    "--out",
                    str(target),
                    "--seed-frames",
                    "20",
                ]
            )
            == 0
        )
    data, motions = _html_motions(out)
    assert [label for label, _ in motions] == ["generated"]
    assert data["frameRate"] == pytest.approx(30.0) and data["units"] == "cm"
    skeleton = Skeleton.from_dict(read_metadata(model)["skeleton"])
    assert data["skeleton"]["names"] == list(skeleton.names)
    from skgru.mocap import forward_kinematics

    expected = forward_kinematics(skeleton, np.load(npy), ground_invariant=False)
    np.testing.assert_allclose(motions[0][1], expected, rtol=1e-5, atol=1e-3)


def test_generate_compare_shows_the_seed_files_continuation(trained, capsys):
    from skgru.mocap import resample

    folder, walk, model = trained
    out = folder / "compare.html"
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "17",
                "--out",
                str(out),
                "--seed-frames",
                "20",
                "--compare",
            ]
        )
        == 0
    )
    assert "--compare" not in capsys.readouterr().out  # the file has all 17 frames
    _, motions = _html_motions(out)
    assert [label for label, _ in motions] == ["real continuation (seed file)", "generated"]
    real = resample(read_bvh(walk), 30.0).positions()
    np.testing.assert_allclose(motions[0][1], real[20:37], rtol=1e-5, atol=1e-3)
    assert motions[1][1].shape == (17, 9, 3)
    # The generated motion starts where the real one goes on.
    assert np.linalg.norm(motions[1][1][0, 0] - motions[0][1][0, 0]) < 20.0


def test_generate_compare_with_a_short_or_used_up_seed_file(trained, capsys):
    folder, walk, model = trained
    out = folder / "short.html"
    # 61 frames at 30 fps: 41 after a 20-frame seed
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "50",
                "--out",
                str(out),
                "--seed-frames",
                "20",
                "--compare",
            ]
        )
        == 0
    )
    assert "has 41 frames after the seed, fewer than the 50 generated" in capsys.readouterr().out
    _, motions = _html_motions(out)
    assert [m.shape[0] for _, m in motions] == [41, 50]
    # a seed that uses every frame of the file leaves nothing to compare with
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "5",
                "--out",
                str(out),
                "--seed-frames",
                "61",
                "--compare",
                "--overwrite",
            ]
        )
        == 0
    )
    assert "has no frames after the first 61" in capsys.readouterr().out
    _, motions = _html_motions(out)
    assert [label for label, _ in motions] == ["generated"]


def test_generate_compare_needs_a_page(trained, tmp_path, capsys):
    _, walk, model = trained
    out = tmp_path / "new.gif"
    assert (
        main(
            [
                "generate",
                str(model),
                "--seed",
                str(walk),
                "--frames",
                "5",
                "--out",
                str(out),
                "--compare",
            ]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert err.startswith("skgru generate: --compare") and ".html" in err
    assert not out.exists()


@pytest.mark.parametrize("suffix", [".npy", ".png", ".bvh"])
def test_a_failed_output_keeps_the_file_that_was_there(suffix, tmp_path, monkeypatch):
    from skgru._commands import generate

    skeleton, channels = _walk(12, 30.0)
    (tmp_path / "in").mkdir()
    write_bvh(tmp_path / "in" / "walk.bvh", skeleton, channels, 30.0, ground_invariant=False)
    motion = read_bvh(tmp_path / "in" / "walk.bvh")
    tmp_path = tmp_path / "out"
    tmp_path.mkdir()
    path = tmp_path / f"out{suffix}"
    generate.write_output(motion, path)
    before = path.read_bytes()

    def half_written(target, *args, **kwargs):
        if hasattr(target, "write"):
            target.write(b"half")
        else:
            with open(target, "wb") as f:
                f.write(b"half")
        raise OSError("No space left on device")

    if suffix == ".bvh":
        # The text is written as it is encoded: a lone surrogate stops it.
        from skgru.mocap import _bvh_writer

        monkeypatch.setattr(_bvh_writer, "_emit_joint", lambda out, *a: out.append("\ud800"))
        error = UnicodeEncodeError
    else:
        monkeypatch.setattr(generate.np, "save", half_written)
        monkeypatch.setattr(generate, "plot_filmstrip", lambda *a, **k: half_written(a[3]))
        error = OSError
    with pytest.raises(error):
        generate.write_output(motion, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_outputs_never_replace_what_the_command_reads_nor_an_unasked_file(trained, capsys):
    folder, walk, model = trained
    seed = folder / "seed_copy.bvh"
    seed.write_bytes(walk.read_bytes())
    generate = ["generate", str(model), "--seed", str(seed), "--frames", "4"]
    a_folder = folder / "frames.npy"
    a_folder.mkdir()
    for argv, message in [
        ([*generate, "--out", str(seed), "--overwrite"], "is a file this command reads"),
        ([*generate, "--out", str(a_folder)], "is a folder"),
        ([*generate, "--out", str(folder / "no" / "x.npy")], "the folder .* does not exist"),
        (["train", str(seed), "--out", str(seed), "--overwrite", *TINY], "this command reads"),
        (["train", str(seed), "--out", str(model), *TINY], "exists; pass --overwrite"),
        (["train", str(walk), "--out", str(seed), "--overwrite", *TINY], "is not one this"),
    ]:
        assert main(argv) == 1
        assert re.search(message, capsys.readouterr().err)
        assert seed.read_bytes() == walk.read_bytes()
    out = folder / "UPPER.NPY"
    assert main([*generate, "--out", str(out)]) == 0
    first = np.load(out)
    assert first.shape == (4, 54) and sorted(folder.glob("*UPPER*")) == [out]
    assert main([*generate, "--out", str(out)]) == 1
    assert "the file exists; pass --overwrite to replace it" in capsys.readouterr().err
    assert main([*generate, "--out", str(out), "--overwrite", "--noise-scale", "1"]) == 0
    assert not np.array_equal(np.load(out), first)


def test_the_version_is_one_line(capsys):
    from skgru import __version__

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out == f"skgru {__version__}\n"


def test_generate_reads_the_seed_with_the_models_up_axis(tmp_path):
    skeleton, channels = _walk(121, 60.0)
    walk = tmp_path / "z_up.bvh"
    write_bvh(walk, skeleton, channels, 60.0, ground_invariant=False, up_axis="z")
    model = tmp_path / "z_up.skgru"
    assert main(["train", str(walk), "--out", str(model), "--up-axis", "z", *TINY]) == 0
    assert read_metadata(model)["up_axis"] == "z"
    runs = {}
    for extra in ([], ["--up-axis", "z"], ["--up-axis", "y"]):
        out = tmp_path / f"new{'_'.join(extra)}.npy"
        argv = ["generate", str(model), "--seed", str(walk), "--frames", "3", "--out", str(out)]
        assert main([*argv, "--seed-frames", "20", *extra]) == 0
        runs[tuple(extra)] = np.load(out)
    # Without --up-axis the seed is read as the training file was, z up: the
    # walker starts upright, 87 above the floor, not lying on it.
    np.testing.assert_array_equal(runs[()], runs[("--up-axis", "z")])
    assert runs[()][0, 5] > 50
    assert np.abs(runs[("--up-axis", "y")] - runs[()]).max() > 1


def test_generate_reads_an_amc_seed_at_the_rate_train_read_it(tmp_path):
    from skgru._commands._options import reading_options

    metadata = {"up_axis": "y", "amc_frame_rate": 60.0}
    given = type("Args", (), {"asf": None, "up_axis": None, "amc_frame_rate": None})()
    assert reading_options(given, metadata)["amc_frame_rate"] == 60.0
    assert reading_options(given, {"up_axis": "y"})["amc_frame_rate"] == 120.0
    given.amc_frame_rate, given.up_axis = 30.0, "z"
    assert reading_options(given, metadata) == {"asf": None, "up_axis": "z", "amc_frame_rate": 30.0}


def test_a_model_saved_in_python_with_motion_metadata_generates_from_the_command(
    trained, tmp_path, capsys
):
    from skgru import save
    from skgru.mocap import motion_metadata, resample

    _, walk, model_path = trained
    model = load(model_path)
    motion = resample(read_bvh(walk), 30.0)
    saved = tmp_path / "python.skgru"
    save(model, saved, metadata=motion_metadata(motion))
    out = tmp_path / "python.npy"
    argv = ["generate", str(saved), "--seed", str(walk), "--frames", "4", "--out", str(out)]
    assert main([*argv, "--seed-frames", "20"]) == 0
    assert np.load(out).shape == (4, 54)
    # Metadata that is not a motion model's, or lacks part of it: one line each.
    for metadata, message in (
        ({"skeleton": motion.skeleton.to_dict(), "frame_rate": 30.0}, "has no motion metadata"),
        (
            {k: v for k, v in motion_metadata(motion).items() if k != "end_sites"},
            "motion metadata lacks end_sites",
        ),
        *(
            (
                {**motion_metadata(motion), "frame_rate": rate},
                f"gives the frame rate {rate!r}, not a positive number",
            )
            for rate in (0, -30.0, "30", None)
        ),
        (
            {**motion_metadata(motion), "end_sites": [[0.0, 1.0, 0.0]]},
            "gives end_sites of type list, not a mapping",
        ),
        (
            {**motion_metadata(motion), "channel_specs": 7},
            "gives channel_specs of type int, not a list per joint",
        ),
        # A frame rate far beyond any motion's: the seed would be resampled
        # into more frames than memory holds.
        ({**motion_metadata(motion), "frame_rate": 1e308}, "would make more than 1000 frames"),
    ):
        save(model, saved, metadata=metadata)
        assert main([*argv, "--seed-frames", "20", "--overwrite"]) == 1
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1
