"""Tests of resampling, on motions whose resampled form is known exactly."""

import numpy as np
import pytest

from skgru.mocap import (
    Motion,
    Skeleton,
    absolute_to_ground_invariant,
    expmap_to_matrix,
    resample,
)

AXIS = np.array([1.0, 2.0, 2.0]) / 3.0  # a unit vector
OMEGA = 0.05  # radians per frame at 120 fps: 6 radians (more than a half turn) in a second


def _spinning(times):
    """Two joints: the root spins about AXIS at a constant rate and moves in a line.

    The child turns the other way at half the rate and its offset grows
    linearly. ``times`` are in frames at 120 fps.
    """
    t = np.asarray(times, dtype=float)
    channels = np.zeros((len(t), 12))
    channels[:, 0:3] = OMEGA * t[:, None] * AXIS
    channels[:, 3:6] = [10.0, -4.0, 900.0] + t[:, None] * [3.0, 1.0, -0.5]
    channels[:, 6:9] = -0.5 * OMEGA * t[:, None] * AXIS[[2, 0, 1]]
    channels[:, 9:12] = [0.0, 0.0, -400.0] + t[:, None] * [0.0, 0.25, 0.0]
    return channels


def _assert_same_motion(got, expected):
    assert got.shape == expected.shape
    for j in range(got.shape[1] // 6):
        rot = slice(6 * j, 6 * j + 3)
        np.testing.assert_allclose(
            expmap_to_matrix(got[:, rot]), expmap_to_matrix(expected[:, rot]), atol=1e-12
        )
        np.testing.assert_allclose(
            got[:, 6 * j + 3 : 6 * j + 6], expected[:, 6 * j + 3 : 6 * j + 6], rtol=0, atol=1e-9
        )


@pytest.mark.parametrize("rate, n_out", [(30.0, 31), (50.0, 51), (200.0, 201), (120.0, 121)])
def test_constant_speed_rotation_is_resampled_exactly(rate, n_out):
    channels = _spinning(np.arange(121))  # one second at 120 fps
    out = resample(channels, rate, source_rate=120.0, ground_invariant=False)
    assert out.shape == (n_out, 12)
    # frame k of the new motion is at k / rate seconds, i.e. 120 k / rate old frames
    _assert_same_motion(out, _spinning(np.arange(n_out) * 120.0 / rate))


@pytest.mark.parametrize(("source", "target"), [(120.0, 1e12), (120.0, 1e308), (1e-300, 30.0)])
def test_a_rate_that_would_make_frames_without_end_is_refused(source, target):
    # 1e12 frames per second asked for terabytes; 1e308 overflowed.
    channels = np.zeros((5, 6))
    with pytest.raises(ValueError, match="would make more than 1000 frames of each one"):
        resample(channels, target, source_rate=source, ground_invariant=False)


def test_whole_factor_keeps_every_nth_frame():
    rng = np.random.default_rng(0)
    channels = rng.normal(size=(41, 18))
    channels[:, 0::6] *= 0.5
    out = resample(channels, 30.0, source_rate=120.0, ground_invariant=False)
    _assert_same_motion(out, channels[::4])


def test_short_way_round():
    # 170 and 190 degrees about z: the midpoint is 180, not 0
    channels = np.zeros((2, 6))
    channels[0, 2] = np.radians(170)
    channels[1, 2] = np.radians(-170)
    out = resample(channels, 2.0, source_rate=1.0, ground_invariant=False)
    np.testing.assert_allclose(expmap_to_matrix(out[1, :3]), np.diag([-1.0, -1.0, 1.0]), atol=1e-12)


def test_motion_keeps_its_skeleton_and_gets_the_new_frame_time():
    skeleton = Skeleton(["root", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]], units="mm")
    specs = (
        ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
        ("Zrotation", "Xrotation", "Yrotation"),
    )
    motion = Motion(skeleton, _spinning(np.arange(121)), 1 / 120, specs, {1: np.ones(3)}, "y")
    out = resample(motion, 50.0)
    assert isinstance(out, Motion)
    assert out.skeleton is skeleton and out.channel_specs == specs and out.up_axis == "y"
    assert out.frame_rate == pytest.approx(50.0) and out.n_frames == 51
    np.testing.assert_allclose(out.end_sites[1], np.ones(3))
    expected = Motion(skeleton, _spinning(np.arange(51) * 2.4), 1 / 50, specs)
    np.testing.assert_allclose(out.positions(), expected.positions(), atol=1e-9)
    # the input is left as it was
    assert motion.n_frames == 121 and motion.frame_rate == pytest.approx(120.0)


def test_ground_invariant_root_goes_through_its_absolute_form():
    # The root turns about the vertical at a constant rate while it slides in
    # a straight line; everything else is still. Heading 0 at the origin first.
    def absolute(times):
        t = np.asarray(times, dtype=float)
        channels = np.zeros((len(t), 12))
        channels[:, 2] = 0.01 * t
        channels[:, 3:6] = t[:, None] * [4.0, 1.5, 0.0] + [0.0, 0.0, 870.0]
        channels[:, 9:12] = [0.0, 0.0, -400.0]
        return channels

    invariant = absolute_to_ground_invariant(absolute(np.arange(121)))
    out = resample(invariant, 50.0, source_rate=120.0, ground_invariant=True)
    expected = absolute_to_ground_invariant(absolute(np.arange(51) * 2.4))
    np.testing.assert_allclose(out, expected, atol=1e-9)
    # per-frame steps scale with the frame rate: 0.01 rad a frame at 120 fps
    np.testing.assert_allclose(out[:, 2], 0.01 * 2.4, atol=1e-12)


def test_bad_input():
    channels = _spinning(np.arange(10))
    with pytest.raises(ValueError, match="source_rate"):
        resample(channels, 30.0)
    with pytest.raises(ValueError, match="ground_invariant"):
        resample(channels, 30.0, source_rate=120.0)
    with pytest.raises(ValueError, match="frame_rate"):
        resample(channels, 0.0, source_rate=120.0, ground_invariant=False)
    with pytest.raises(ValueError, match=r"6 \* n_joints"):
        resample(channels[:, :7], 30.0, source_rate=120.0, ground_invariant=False)
    with pytest.raises(ValueError, match="NaN"):
        resample(np.full((3, 6), np.nan), 30.0, source_rate=120.0, ground_invariant=False)
    with pytest.raises(ValueError, match="at least 2 frames"):
        resample(channels[:3], 30.0, source_rate=120.0, ground_invariant=True)
    motion = Motion(Skeleton(["a", "b"], [-1, 0], np.zeros((2, 3))), channels, 1 / 120, ((), ()))
    with pytest.raises(ValueError, match="only with arrays"):
        resample(motion, 30.0, source_rate=120.0)
