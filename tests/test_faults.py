"""The faults that actually happen: divergence, Ctrl-C, damaged files, new processes.

Each test drives a real failure (a learning rate that really blows the loss
up, an interrupt raised from inside training, bytes cut off a saved file)
and checks that the estimator is left in a state it can be used from.
"""

import os
import pickle
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import joblib
import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from skgru import GRUSequenceRegressor, TanhSequenceRegressor
from skgru._base import VersionMismatchWarning
from skgru._nn import devices, training
from skgru.persistence import FORMAT_VERSION, MAGIC, load, save

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")

MODELS = [
    pytest.param(GRUSequenceRegressor, {}, id="gru"),
    pytest.param(GRUSequenceRegressor, {"reset_after": False}, id="gru-paper"),
    pytest.param(TanhSequenceRegressor, {}, id="tanh"),
]


@pytest.fixture
def seqs():
    return np.random.RandomState(0).normal(size=(6, 9, 3))


def _small(cls, extra, **params):
    return cls(**{"hidden_size": 6, "max_iter": 4, "random_state": 0, **extra, **params})


def _blow_up(model):
    # A learning rate this high without clipping overflows the weights on the
    # first step; large inputs make the first loss huge as well.
    return model.set_params(learning_rate_init=1e30, max_grad_norm=None)


# -------------------------------------------------------------- divergence


@pytest.mark.parametrize("cls, extra", MODELS)
def test_a_diverging_first_fit_raises_the_divergence_error_and_fits_nothing(
    cls, extra, seqs
):
    model = _blow_up(_small(cls, extra))
    with pytest.raises(ValueError, match=r"Training diverged.*max_grad_norm=None"):
        model.fit(seqs * 1e3)
    with pytest.raises(NotFittedError):
        model.predict(seqs)
    assert not hasattr(model, "n_features_in_")
    # The same estimator fits normally once the cause is removed.
    model.set_params(learning_rate_init=0.01, max_grad_norm=1.0).fit(seqs)
    assert np.isfinite(model.predict(seqs)).all()


@pytest.mark.parametrize("cls, extra", MODELS)
def test_a_diverging_refit_without_warm_start_keeps_the_fitted_model(cls, extra, seqs):
    model = _small(cls, extra).fit(seqs)
    before = model.predict(seqs)
    wider = np.concatenate([seqs, seqs], axis=2) * 1e3
    with pytest.raises(ValueError, match="Training diverged"):
        _blow_up(model).fit(wider)
    # Nothing of the failed fit leaks in: the width and the network are the old ones.
    assert model.n_features_in_ == 3
    np.testing.assert_array_equal(model.predict(seqs), before)


@pytest.mark.parametrize("cls, extra", MODELS)
def test_a_diverging_warm_start_keeps_the_previous_state_and_can_continue(
    cls, extra, seqs
):
    reference = _small(cls, extra, warm_start=True).fit(seqs)
    state = (reference.predict(seqs), reference.n_iter_, list(reference.loss_curve_))
    reference.fit(seqs)  # a second, normal warm fit

    model = _small(cls, extra, warm_start=True).fit(seqs)
    with pytest.raises(ValueError, match="previous fitted state was kept"):
        _blow_up(model).fit(seqs * 1e3)
    np.testing.assert_array_equal(model.predict(seqs), state[0])
    assert model.n_iter_ == state[1] and model.loss_curve_ == state[2]

    # Kept means all of it, the optimiser's moments included: continuing now
    # gives exactly what continuing without the failed fit gave.
    model.set_params(learning_rate_init=0.01, max_grad_norm=1.0).fit(seqs)
    np.testing.assert_array_equal(model.predict(seqs), reference.predict(seqs))
    assert model.loss_curve_ == reference.loss_curve_


# --------------------------------------------------------- KeyboardInterrupt


def _interrupt_batch(monkeypatch, at_call):
    """Make the ``at_call``-th training batch raise KeyboardInterrupt."""
    calls = {"n": 0}
    original = training.Trainer.batch_loss

    def interrupted(self, index, noise=False):
        if noise:
            calls["n"] += 1
            if calls["n"] == at_call:
                raise KeyboardInterrupt
        return original(self, index, noise)

    monkeypatch.setattr(training.Trainer, "batch_loss", interrupted)


@pytest.mark.parametrize("cls, extra", MODELS)
@pytest.mark.parametrize("at_batch", [1, 5])
def test_an_interrupted_fit_keeps_a_consistent_partial_model(
    cls, extra, at_batch, seqs, monkeypatch, tmp_path
):
    # Two batches per epoch: batch 1 is before any step, batch 5 is half-way
    # through the third epoch.
    _interrupt_batch(monkeypatch, at_batch)
    model = _small(cls, extra, batch_size=3, max_iter=50)
    with pytest.warns(UserWarning, match="interrupted"):
        model.fit(seqs)
    monkeypatch.undo()

    completed = (at_batch - 1) // 2
    assert len(model.loss_curve_) == completed
    assert model.n_iter_ == max(completed, 1)
    pred = model.predict(seqs)
    assert pred.shape == seqs.shape and np.isfinite(pred).all()
    assert np.isfinite(model.sample(seqs, 4)).all()
    assert np.isfinite(model.score(seqs))
    assert np.isfinite(model.residual_std_).all()
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(model)).predict(seqs), pred)
    np.testing.assert_array_equal(load(save(model, tmp_path / "m.skgru")).predict(seqs), pred)


def test_an_interrupted_warm_start_continues_from_where_it_stopped(seqs, monkeypatch):
    model = _small(GRUSequenceRegressor, {}, warm_start=True, batch_size=3).fit(seqs)
    n_before = model.n_iter_
    _interrupt_batch(monkeypatch, 4)
    with pytest.warns(UserWarning, match="interrupted"):
        model.fit(seqs)
    monkeypatch.undo()
    assert model.n_iter_ == n_before + 1 == len(model.loss_curve_)
    model.fit(seqs)
    assert model.n_iter_ == n_before + 1 + 4 == len(model.loss_curve_)
    assert np.isfinite(model.predict(seqs)).all()


@pytest.mark.parametrize("where", ["Trainer.__init__", "_residual_std"])
def test_an_interrupt_outside_the_epochs_leaves_the_previous_model_whole(
    where, seqs, monkeypatch
):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    before = model.predict(seqs)
    fitted = {k: v for k, v in vars(model).items() if k.endswith("_")}

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    if where == "Trainer.__init__":
        monkeypatch.setattr(training.Trainer, "__init__", interrupt)
    else:
        monkeypatch.setattr(GRUSequenceRegressor, "_residual_std", interrupt)
    wider = np.concatenate([seqs, seqs], axis=2)
    with pytest.raises(KeyboardInterrupt):
        model.fit(wider)
    monkeypatch.undo()

    # Not a mix of two fits: every fitted attribute is the previous fit's.
    assert {k for k in vars(model) if k.endswith("_")} == set(fitted)
    for key, value in fitted.items():
        assert getattr(model, key) is value, key
    np.testing.assert_array_equal(model.predict(seqs), before)


# ------------------------------------------------------------- damaged files


@pytest.fixture
def saved(seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    path = save(model, tmp_path / "model.skgru")
    return model, path


def _cut_points(size):
    header_end = len(MAGIC) + 4
    return sorted({0, 3, len(MAGIC), header_end - 1, header_end + 5, size // 2, size - 1})


def test_load_gives_back_the_saved_model(saved, seqs):
    model, path = saved
    loaded = load(path)
    assert type(loaded) is type(model) and loaded is not model
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))
    np.testing.assert_array_equal(loaded.sample(seqs, 5), model.sample(seqs, 5))


def test_a_truncated_file_raises_a_clear_error_naming_the_path(saved, tmp_path):
    _, path = saved
    data = open(path, "rb").read()
    for cut in _cut_points(len(data)):
        damaged = tmp_path / f"cut{cut}.skgru"
        damaged.write_bytes(data[:cut])
        with pytest.raises(ValueError, match="is truncated") as info:
            load(damaged)
        assert str(damaged) in str(info.value)


def test_a_corrupt_file_raises_instead_of_loading(saved, tmp_path):
    _, path = saved
    data = bytearray(open(path, "rb").read())
    flipped = bytearray(data)
    flipped[-10] ^= 0xFF
    cases = {
        "flipped": bytes(flipped),
        "extra": bytes(data) + b"\x00",
        "header": bytes(data[: len(MAGIC)]) + (10**6).to_bytes(4, "big")
        + bytes(data[len(MAGIC) + 4 :]),
    }
    for name, blob in cases.items():
        damaged = tmp_path / f"{name}.skgru"
        damaged.write_bytes(blob)
        with pytest.raises(ValueError, match="corrupt") as info:
            load(damaged)
        assert str(damaged) in str(info.value)


def test_files_that_are_not_skgru_model_files_are_refused(saved, tmp_path):
    model, _ = saved
    pickled = tmp_path / "model.pkl"
    pickled.write_bytes(pickle.dumps(model))
    dumped = joblib.dump(model, tmp_path / "model.joblib")[0]
    for path in (pickled, dumped):
        with pytest.raises(ValueError, match="not a model file written by skgru.save"):
            load(path)
    with pytest.raises(ValueError, match="no such file"):
        load(tmp_path / "missing.skgru")
    with pytest.raises(TypeError, match="path must be a str or os.PathLike"):
        load(3)
    with pytest.raises(ValueError, match="folder .* does not exist"):
        save(model, tmp_path / "nowhere" / "model.skgru")


def test_a_file_from_a_newer_format_asks_for_an_upgrade(saved, tmp_path):
    _, path = saved
    data = open(path, "rb").read()
    newer = data.replace(
        f'"format": {FORMAT_VERSION}'.encode(), f'"format": {FORMAT_VERSION + 1}'.encode()
    )
    assert newer != data
    (tmp_path / "newer.skgru").write_bytes(newer)
    with pytest.raises(ValueError, match="Upgrade skgru"):
        load(tmp_path / "newer.skgru")


def test_an_intact_file_that_cannot_be_rebuilt_says_so(seqs, tmp_path, monkeypatch):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")

    def broken(self, state):
        raise AttributeError("no attribute 'module_' in this version")

    monkeypatch.setattr(GRUSequenceRegressor, "__setstate__", broken)
    with pytest.raises(ValueError, match="intact but .* cannot rebuild"):
        load(path)


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_a_failed_save_leaves_the_previous_file_untouched(saved, seqs, monkeypatch):
    model, path = saved
    good = open(path, "rb").read()
    folder = Path(path).parent

    # The model cannot be pickled: nothing is written at all.
    model.unpicklable_ = lambda: None
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        save(model, path)
    del model.unpicklable_

    # The process dies while the new file is being flushed, or at the rename.
    for name in ("fsync", "replace"):
        def crash(*args, **kwargs):
            raise KeyboardInterrupt

        monkeypatch.setattr(os, name, crash)
        with pytest.raises(KeyboardInterrupt):
            save(model, path)
        monkeypatch.undo()
        assert open(path, "rb").read() == good
        assert _leftovers(folder) == []
    np.testing.assert_array_equal(load(path).predict(seqs), model.predict(seqs))


def test_save_keeps_the_usual_file_permissions(saved, tmp_path):
    _, path = saved
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask


# ------------------------------------------------------------- fresh process


LOADER = textwrap.dedent(
    """
    import pickle, sys, warnings
    import joblib, numpy as np
    from skgru.persistence import load
    warnings.simplefilter("error", category=Warning)
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    folder = sys.argv[1]
    X = np.load(folder + "/X.npy")
    out = {}
    for name in sys.argv[2:]:
        out[name + "-skgru"] = load(f"{folder}/{name}.skgru").predict(X)
        out[name + "-joblib"] = joblib.load(f"{folder}/{name}.joblib").predict(X)
        with open(f"{folder}/{name}.pkl", "rb") as f:
            out[name + "-pickle"] = pickle.load(f).predict(X)
    np.savez(folder + "/predictions.npz", **out)
    """
)


def test_a_saved_model_loads_in_a_fresh_process_with_identical_predictions(seqs, tmp_path):
    expected = {}
    names = []
    for param in MODELS:
        cls, extra = param.values
        name = param.id
        names.append(name)
        model = _small(cls, extra).fit(seqs)
        save(model, tmp_path / f"{name}.skgru")
        joblib.dump(model, tmp_path / f"{name}.joblib")
        (tmp_path / f"{name}.pkl").write_bytes(pickle.dumps(model))
        for fmt in ("skgru", "joblib", "pickle"):
            expected[f"{name}-{fmt}"] = model.predict(seqs)
    np.save(tmp_path / "X.npy", seqs)

    env = dict(os.environ, PYTHONHASHSEED="0")
    result = subprocess.run(
        [sys.executable, "-c", LOADER, str(tmp_path), *names],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert result.returncode == 0, result.stderr
    got = np.load(tmp_path / "predictions.npz")
    assert sorted(got.files) == sorted(expected)
    for key, value in expected.items():
        np.testing.assert_array_equal(got[key], value, err_msg=key)


def test_loading_a_file_saved_by_another_version_warns(saved, seqs, monkeypatch):
    model, path = saved
    monkeypatch.setattr("skgru._base.__version__", "9.9.9")
    with pytest.warns(VersionMismatchWarning, match="9.9.9"):
        loaded = load(path)
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))
    with warnings.catch_warnings():
        warnings.simplefilter("error", VersionMismatchWarning)
        monkeypatch.undo()
        load(path)
