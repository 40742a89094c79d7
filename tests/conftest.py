"""Shared test fixtures.

The MIT walking file is looked up through the ``SKGRU_MIT_WALKING`` environment
variable, then at ``../shared/data/motion.mat`` beside the project root; the
folder of the CMU motion-prediction benchmark (with ``train/`` and ``test/``)
through ``SKGRU_CMU_MOTION_PREDICTION``, then at
``../shared/data/cmu-motion-prediction/``. Where they are absent, tests that
need them are skipped with a reason, unless ``SKGRU_REQUIRE_DATA=1`` is set (CI
sets it), in which case they fail.
"""

import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, TanhSequenceRegressor
from skgru._nn import training

# One torch thread: with another process on a small machine, more threads make
# these tiny models many times slower, and results must not depend on it.
torch.set_num_threads(1)

#: The three recurrent models, as (class, extra parameters), for parametrize.
MODELS = [
    pytest.param(GRUSequenceRegressor, {}, id="gru"),
    pytest.param(GRUSequenceRegressor, {"reset_after": False}, id="gru-paper"),
    pytest.param(TanhSequenceRegressor, {}, id="tanh"),
]
#: The same three, as factories taking the other parameters.
MODEL_FACTORIES = [
    pytest.param(lambda cls=p.values[0], extra=p.values[1], **kw: cls(**extra, **kw), id=p.id)
    for p in MODELS
]

PROJECT_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MIT_PATH = PROJECT_ROOT.parent / "shared" / "data" / "motion.mat"
DEFAULT_CMU_PATH = PROJECT_ROOT.parent / "shared" / "data" / "cmu-motion-prediction"


def _mit_path():
    env = os.environ.get("SKGRU_MIT_WALKING")
    return Path(env) if env else DEFAULT_MIT_PATH


@pytest.fixture
def seqs():
    """Six sequences of 9 steps and 3 features, standard normal."""
    return np.random.RandomState(0).normal(size=(6, 9, 3))


def _missing(reason):
    """Skip a test whose data is absent, or fail it under ``SKGRU_REQUIRE_DATA=1`` (CI)."""
    if os.environ.get("SKGRU_REQUIRE_DATA") == "1":
        pytest.fail(reason)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def mit_path():
    """Path to the MIT walking ``motion.mat`` file, or skip."""
    path = _mit_path()
    if not path.is_file():
        reason = (
            f"MIT walking data not found at {path}; set SKGRU_MIT_WALKING to the path of motion.mat"
        )
        _missing(reason)
    return path


@pytest.fixture(scope="session")
def cmu_path():
    """The folder of the CMU motion-prediction benchmark (``train/``, ``test/``), or skip."""
    env = os.environ.get("SKGRU_CMU_MOTION_PREDICTION")
    path = Path(env) if env else DEFAULT_CMU_PATH
    if not ((path / "train").is_dir() and (path / "test").is_dir()):
        reason = (
            f"CMU motion-prediction data not found at {path}; set "
            "SKGRU_CMU_MOTION_PREDICTION to the folder that holds its train/ and test/"
        )
        _missing(reason)
    return path


@pytest.fixture(scope="session")
def mit_raw(mit_path):
    """The three raw MIT sequences, each a float64 array (T_i, 108)."""
    from scipy.io import loadmat

    motion = loadmat(mit_path)["Motion"]
    return [np.asarray(motion[0, i], dtype=np.float64) for i in range(motion.shape[1])]


@pytest.fixture(scope="session")
def readme_columns():
    """The 49 varying columns, as the data README lists them (0-based)."""
    return np.r_[
        0:6,
        6:9,
        13,
        18:21,
        25,
        30:33,
        37,
        42:45,
        49,
        54:57,
        60:63,
        66:69,
        72:75,
        78:81,
        84:87,
        90:93,
        96:99,
        102:105,
    ]


@pytest.fixture(scope="session")
def walking(mit_path):
    """The MIT walking data as :func:`skgru.datasets.load_mit_walking` returns it."""
    from skgru.datasets import load_mit_walking

    return load_mit_walking(mit_path)


@pytest.fixture(scope="session")
def walk_windows(mit_raw):
    """Real MIT frames: 12 windows of 40 frames (3D) and 3 ragged sequences."""
    seq = mit_raw[2]
    windows = np.stack([seq[i * 40 : (i + 1) * 40] for i in range(12)])
    ragged = [mit_raw[0][:50], mit_raw[1][:35], mit_raw[2][:60]]
    return windows, ragged


def small_mocap_pipeline(**kw):
    """``Pipeline([MocapNormalizer(), GRUSequenceRegressor()])``, small and quick to fit."""
    from sklearn.pipeline import Pipeline

    from skgru.preprocessing import MocapNormalizer

    params = dict(hidden_size=8, max_iter=3, random_state=0)
    params.update(kw)
    return Pipeline([("norm", MocapNormalizer()), ("gru", GRUSequenceRegressor(**params))])


def one_epoch_network(X, **params):
    """The float64 network of a one-epoch GRUSequenceRegressor fit on ``X``, whole sequences."""
    model = GRUSequenceRegressor(
        hidden_size=4, max_iter=1, dtype="float64", random_state=0, window_length=None, **params
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(X)
    return model.module_


def next_step_trainer(module, X, *, learning_rate=0.01, **options):
    """A ``Trainer`` of ``module`` on the next-step samples of ``X``, every step real."""
    inputs, targets = X[:, :-1], X[:, 1:]
    return training.Trainer(
        module,
        inputs,
        targets,
        np.ones(inputs.shape[:2]),
        optimizer=training.make_optimizer(module, learning_rate=learning_rate),
        **options,
    )
