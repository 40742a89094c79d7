"""Tests of the drawings: files are written, decodable and not blank."""

import sys

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
Image = pytest.importorskip("PIL.Image")

from skgru.mocap import (  # noqa: E402
    Skeleton,
    forward_kinematics,
    plot_feature_means,
    plot_filmstrip,
    render_mit_examples,
    save_gif,
)

LEFT_BLUE = np.array([0x1F, 0x77, 0xB4])
RIGHT_RED = np.array([0xD6, 0x27, 0x28])


@pytest.fixture(scope="module")
def walk(mit_path):
    from scipy.io import loadmat

    data = loadmat(mit_path, squeeze_me=True, struct_as_record=False)
    channels = np.asarray(np.atleast_1d(data["Motion"])[2][:120], dtype=np.float64)
    skeleton = Skeleton.from_mit_tree(data["skel"].tree, channels)
    return skeleton, forward_kinematics(skeleton, channels)


def _pixels(path):
    with Image.open(path) as im:
        return im.size, np.asarray(im.convert("RGB"), dtype=np.int64)


def _has_colour(pixels, colour, tol=30):
    return bool(np.any(np.abs(pixels - colour).max(axis=-1) <= tol))


def test_filmstrip_png(walk, tmp_path):
    skeleton, positions = walk
    path = tmp_path / "strip.png"
    fig = plot_filmstrip(positions, skeleton, [0, 10, 20, 30], path, frame_rate=30.0, dpi=60)
    assert fig.axes and len(fig.axes[0].lines) >= 4 * len(skeleton.bones)
    size, pixels = _pixels(path)
    assert size[0] > size[1] > 50  # a wide strip
    assert pixels.std() > 0
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10
    # left limbs and right limbs appear in their own colours
    assert _has_colour(pixels, LEFT_BLUE) and _has_colour(pixels, RIGHT_RED)


def test_filmstrip_front_view_into_given_axes(walk):
    from matplotlib.figure import Figure

    skeleton, positions = walk
    fig = Figure()
    ax = fig.add_subplot(1, 1, 1)
    assert plot_filmstrip(positions, skeleton, [5], view="front", ax=ax) is fig
    # figures are upright: the drawn y range covers the body's height
    assert ax.get_ylim()[1] > 1400


def test_gif(walk, tmp_path):
    skeleton, positions = walk
    path = tmp_path / "walk.gif"
    out = save_gif(positions, skeleton, path, frame_rate=30.0, step=3, max_frames=8, figsize=(2, 2), dpi=40)
    assert out == str(path)
    with Image.open(path) as im:
        assert im.size == (80, 80)
        assert im.n_frames == 8
        # 30 fps with step 3 plays at 10 fps: 100 ms per frame
        assert im.info["duration"] == pytest.approx(100, abs=10)
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=np.int64))
    assert all(f.std() > 0 for f in frames)
    assert np.abs(frames[0] - frames[4]).max() > 0  # the figure moves


def test_feature_means(tmp_path):
    rng = np.random.default_rng(0)
    real = rng.normal(size=(120, 49)) + np.sin(np.linspace(0, 6, 120))[:, None]
    generated = rng.normal(size=(80, 49))
    path = tmp_path / "means.png"
    fig = plot_feature_means(real, generated, 40, path, generated_start=40, dpi=60)
    ax = fig.axes[0]
    solid, dashed = ax.lines[-2], ax.lines[-1]
    assert solid.get_linestyle() == "-" and dashed.get_linestyle() == "--"
    np.testing.assert_allclose(solid.get_ydata(), real.mean(axis=1))
    np.testing.assert_allclose(dashed.get_xdata(), np.arange(40, 120))
    assert ax.get_xlabel() == "time step" and "49 features" in ax.get_ylabel()
    size, pixels = _pixels(path)
    assert size[0] > 100 and pixels.std() > 0
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10
    fig = plot_feature_means(real, real, 10, frame_rate=30.0)
    assert fig.axes[0].get_xlabel() == "time (s)"


def test_bad_input(walk):
    skeleton, positions = walk
    with pytest.raises(ValueError, match=r"shape \(n_frames, 18, 3\)"):
        plot_filmstrip(positions[:, :5], skeleton, [0])
    with pytest.raises(ValueError, match="frames must index"):
        plot_filmstrip(positions, skeleton, [0, 500])
    with pytest.raises(ValueError, match="view"):
        plot_filmstrip(positions, skeleton, [0], view="top")
    with pytest.raises(ValueError, match="step"):
        save_gif(positions, skeleton, "never.gif", step=0)
    with pytest.raises(ValueError, match="same number of features"):
        plot_feature_means(np.zeros((5, 49)), np.zeros((5, 48)), 2)
    with pytest.raises(ValueError, match="NaN"):
        plot_feature_means(np.full((5, 3), np.nan), np.zeros((5, 3)), 2)


def test_missing_matplotlib_says_how_to_install(walk, monkeypatch):
    skeleton, positions = walk
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r"pip install skgru\[plot\]"):
        plot_filmstrip(positions, skeleton, [0])


def test_render_mit_examples(mit_path, tmp_path):
    paths = render_mit_examples(mit_path, tmp_path / "pics", n_filmstrip=3, gif_frames=4)
    for key in ("filmstrip", "gif"):
        size, pixels = _pixels(paths[key])
        assert min(size) > 50 and pixels.std() > 0
