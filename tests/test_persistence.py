"""Saving and loading models: the safe format, the pickle format, damaged files.

The safe format (the default of :func:`skgru.save`) must give back the same
model bit for bit, never unpickle, never import what a file names, and turn
every damaged or crafted file into a ValueError that names the path. Pickle,
joblib and the pickle format keep working for files one trusts.
"""

import hashlib
import importlib
import io
import json
import os
import pathlib
import pickle
import re
import stat
import struct
import subprocess
import sys
import textwrap
import warnings
import zipfile
from pathlib import Path

import joblib
import numpy as np
import pytest
import torch
from conftest import small_mocap_pipeline
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import InvalidParameterError

from skgru import GRUSequenceRegressor, MocapNormalizer, TanhSequenceRegressor
from skgru._nn import devices
from skgru._nn.network import SequenceNetwork
from skgru.exceptions import VersionMismatchWarning
from skgru.persistence import FORMAT_VERSION, MAGIC, load, read_metadata, save

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")

MODELS = [
    pytest.param(GRUSequenceRegressor, {}, id="gru"),
    pytest.param(GRUSequenceRegressor, {"reset_after": False}, id="gru-paper"),
    pytest.param(TanhSequenceRegressor, {}, id="tanh"),
]
ALL_MODELS = [
    pytest.param(lambda **kw: GRUSequenceRegressor(**kw), id="gru"),
    pytest.param(lambda **kw: GRUSequenceRegressor(reset_after=False, **kw), id="gru-paper"),
    pytest.param(lambda **kw: TanhSequenceRegressor(**kw), id="tanh"),
]
FAST = dict(hidden_size=6, max_iter=5, random_state=0)


@pytest.fixture
def seqs():
    return np.random.RandomState(0).normal(size=(6, 9, 3))


def _small(cls, extra, **params):
    return cls(**{"hidden_size": 6, "max_iter": 4, "random_state": 0, **extra, **params})


# ------------------------------------------------------- reading the layout


def _split(data):
    """The header (a dict) and the payload of a file of format 2."""
    start = len(MAGIC) + 4
    length = int.from_bytes(data[len(MAGIC) : start], "big")
    header = json.loads(data[start : start + length])
    return header, data[start + length + 32 :]


def _assemble(header, payload, *, resign=True, fix_payload=True):
    """A file of format 2 from its parts, with checksums that match (or not)."""
    if fix_payload:
        header = {
            **header,
            "payload_bytes": len(payload),
            "sha256": hashlib.sha256(payload).hexdigest(),
        }
    raw = json.dumps(header, sort_keys=True).encode("utf-8")
    digest = hashlib.sha256(raw).digest() if resign else b"\x00" * 32
    return MAGIC + len(raw).to_bytes(4, "big") + raw + digest + payload


def _legacy_file(model, path):
    """A file as skgru wrote it before the safe format: format 1, a pickle."""
    payload = pickle.dumps(model, protocol=pickle.HIGHEST_PROTOCOL)
    header = json.dumps(
        {
            "format": 1,
            "skgru_version": "0.1.0",
            "payload_bytes": len(payload),
            "sha256": hashlib.sha256(payload).hexdigest(),
            "type": "x.Model",
        },
        sort_keys=True,
    ).encode("utf-8")
    Path(path).write_bytes(MAGIC + len(header).to_bytes(4, "big") + header + payload)
    return path


def _members(payload):
    """The .npz archive of a safe payload: its JSON document and its arrays."""
    with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
        arrays = {key: npz[key] for key in npz.files}
    document = json.loads(arrays.pop("model").tobytes())
    return document, arrays


def _payload(document, arrays, **extra):
    buffer = io.BytesIO()
    text = json.dumps(document).encode("utf-8")
    np.savez(buffer, model=np.frombuffer(text, dtype=np.uint8), **arrays, **extra)
    return buffer.getvalue()


def _rewrite(path, edit, target=None):
    """Rewrite the document of the safe file at ``path`` with ``edit``, checksums fixed."""
    header, payload = _split(Path(path).read_bytes())
    document, arrays = _members(payload)
    edit(document, arrays)
    target = Path(target or path)
    target.write_bytes(_assemble(header, _payload(document, arrays)))
    return target


# ------------------------------------------------------ comparing two models


def _assert_same_value(a, b, where):
    assert type(a) is type(b), where
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.requires_grad == b.requires_grad, where
        assert torch.equal(a, b), where
    elif isinstance(a, SequenceNetwork):
        assert a.config == b.config and a.training == b.training, where
        _assert_same_value(dict(a.state_dict()), dict(b.state_dict()), where)
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for key in a:
            _assert_same_value(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same_value(x, y, f"{where}[{i}]")
    elif hasattr(a, "get_params"):
        _assert_same_value(a.__getstate__(), b.__getstate__(), type(a).__name__)
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    else:
        assert a == b, where


def _assert_same_outputs(a, b, X, y=None):
    """predict, score and sample (deterministic and noisy), bit for bit."""
    pa, pb = a.predict(X), b.predict(X)
    for x, z in zip(pa if isinstance(pa, list) else [pa], pb if isinstance(pb, list) else [pb]):
        assert x.dtype == z.dtype
        np.testing.assert_array_equal(x, z)
    assert a.score(X, y) == b.score(X, y)
    if y is None:
        seed = X[:2] if isinstance(X, list) else X[:2, :5]
        np.testing.assert_array_equal(a.sample(seed, 6), b.sample(seed, 6))
        np.testing.assert_array_equal(
            a.sample(seed, 6, noise_scale=0.7, random_state=2),
            b.sample(seed, 6, noise_scale=0.7, random_state=2),
        )


def _round_trip(model, path, **kwargs):
    loaded = load(save(model, path, **kwargs))
    assert loaded is not model
    _assert_same_value(model, loaded, type(model).__name__)
    return loaded


# ------------------------------------------------- round trips, bit for bit


def _data():
    rng = np.random.RandomState(0)
    X = np.cumsum(rng.normal(size=(6, 12, 3)), axis=1) * 0.3
    ragged = [X[0, :12], X[1, :7], X[2, :9]]
    return rng, X, ragged


def _cases():
    rng, X, ragged = _data()
    per_step = np.roll(X[..., :2], 2, axis=1)
    return {
        "next-step": (X, None),
        "next-step-ragged": (ragged, None),
        "per-step": (X, per_step),
        "per-step-ragged": (ragged, [s[:, :1] ** 2 for s in ragged]),
        "last-1d": (X, rng.normal(size=6)),
        "last-2d": (X, rng.normal(size=(6, 2))),
        "2d": (X[:, 0], rng.normal(size=6)),
    }


@pytest.mark.parametrize("cls, extra", MODELS)
@pytest.mark.parametrize("case", list(_cases()))
def test_safe_round_trips_are_bit_identical_for_every_target_kind(cls, extra, case, tmp_path):
    X, y = _cases()[case]
    model = _small(cls, extra, max_iter=2).fit(X, y)
    loaded = _round_trip(model, tmp_path / "m.skgru")
    assert type(loaded) is cls and loaded.get_params() == model.get_params()
    _assert_same_outputs(model, loaded, X, y)


@pytest.mark.parametrize(
    "params",
    [
        {"dtype": "float64"},
        {"dtype": "float64", "solver": "sgd", "num_layers": 2, "residual": True},
        {"early_stopping": True, "validation_fraction": 0.5, "window_length": None},
        {"input_noise": 0.1, "rollout_steps": 2, "window_length": 6, "window_stride": 3},
        {"loss": "gaussian", "learning_rate": "adaptive"},
        {"input_differences": "only", "loss": "gaussian"},
    ],
)
def test_safe_round_trips_keep_dtype_and_training_options(params, tmp_path):
    _, X, _ = _data()
    model = _small(GRUSequenceRegressor, {}, max_iter=3, **params).fit(X)
    loaded = _round_trip(model, tmp_path / "m.skgru")
    dtype = next(loaded.module_.parameters()).dtype
    assert dtype == {"float64": torch.float64}.get(params.get("dtype"), torch.float32)
    _assert_same_outputs(model, loaded, X)


def test_feature_names_of_a_dataframe_round_trip(tmp_path):
    pd = pytest.importorskip("pandas")
    X = pd.DataFrame(np.random.RandomState(0).normal(size=(20, 3)), columns=["a", "b", "c"])
    y = X["a"].to_numpy() * 2
    model = _small(TanhSequenceRegressor, {}).fit(X, y)
    loaded = _round_trip(model, tmp_path / "m.skgru")
    assert loaded.feature_names_in_.dtype == object
    assert list(loaded.feature_names_in_) == ["a", "b", "c"]
    _assert_same_outputs(model, loaded, X, y)


def _walks():
    """Motion-like sequences: a constant channel (a bone length), and a root."""
    rng = np.random.RandomState(3)
    X = np.cumsum(rng.normal(size=(4, 30, 8)), axis=1) * 0.1
    X[..., 6] = 3.25
    return X


@pytest.mark.parametrize(
    "normalizer",
    [
        {},
        {"root_transform": True, "initial_heading": 0.5, "initial_position": (1.0, -2.0)},
    ],
)
def test_a_pipeline_with_mocap_normalizer_round_trips(normalizer, tmp_path):
    X = _walks()
    pipe = Pipeline(
        [
            ("norm", MocapNormalizer(**normalizer)),
            ("gru", GRUSequenceRegressor(hidden_size=5, max_iter=2, random_state=0)),
        ]
    ).fit(X)
    loaded = _round_trip(pipe, tmp_path / "pipe.skgru")
    assert [name for name, _ in loaded.steps] == ["norm", "gru"]
    assert loaded.get_params(deep=False).keys() == pipe.get_params(deep=False).keys()
    assert loaded["norm"].initial_position == pipe["norm"].initial_position
    np.testing.assert_array_equal(loaded.predict(X), pipe.predict(X))
    assert loaded.score(X) == pipe.score(X)
    seed = loaded["norm"].transform(X[:2, :10])
    np.testing.assert_array_equal(seed, pipe["norm"].transform(X[:2, :10]))
    walked = [p["norm"].inverse_transform(p["gru"].sample(seed, 8)) for p in (pipe, loaded)]
    np.testing.assert_array_equal(walked[0], walked[1])


def test_a_normalizer_set_to_output_tables_round_trips(tmp_path):
    pytest.importorskip("pandas")
    frames = _walks()[0]
    norm = MocapNormalizer().set_output(transform="pandas").fit(frames)
    loaded = _round_trip(norm, tmp_path / "norm.skgru")
    assert type(loaded.transform(frames)).__name__ == "DataFrame"
    np.testing.assert_array_equal(loaded.transform(frames), norm.transform(frames))


@pytest.mark.parametrize("solver", ["adam", "sgd"])
def test_warm_start_after_loading_continues_exactly(solver, tmp_path):
    _, X, _ = _data()
    model = _small(GRUSequenceRegressor, {}, max_iter=3, solver=solver).fit(X)
    loaded = load(save(model, tmp_path / "m.skgru"))
    for m in (model, loaded):
        m.set_params(warm_start=True, max_iter=3).fit(X)
    assert loaded.n_iter_ == model.n_iter_ == 6
    assert loaded.loss_curve_ == model.loss_curve_
    _assert_same_value(model, loaded, "continued")
    _assert_same_outputs(model, loaded, X)


def test_a_float64_model_continued_after_loading_stays_float64(tmp_path):
    _, X, _ = _data()
    model = _small(TanhSequenceRegressor, {}, dtype="float64", max_iter=2).fit(X)
    loaded = load(save(model, tmp_path / "m.skgru")).set_params(warm_start=True)
    model.set_params(warm_start=True).fit(X)
    loaded.fit(X)
    assert all(p.dtype == torch.float64 for p in loaded.module_.parameters())
    _assert_same_outputs(model, loaded, X)


def test_an_unfitted_estimator_round_trips(tmp_path):
    model = GRUSequenceRegressor(hidden_size=3, solver="sgd", window_length=None)
    loaded = _round_trip(model, tmp_path / "m.skgru")
    assert loaded.get_params() == model.get_params() and not hasattr(loaded, "module_")


def test_loading_leaves_the_global_random_state_alone(seqs, tmp_path):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    torch_state, numpy_state = torch.random.get_rng_state(), np.random.get_state()
    load(path)
    assert torch.equal(torch.random.get_rng_state(), torch_state)
    assert np.array_equal(np.random.get_state()[1], numpy_state[1])


def test_saving_the_same_model_twice_writes_the_same_bytes(seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    first = Path(save(model, tmp_path / "a.skgru")).read_bytes()
    assert Path(save(model, tmp_path / "b.skgru")).read_bytes() == first


def test_the_payload_is_an_npz_archive_of_data(seqs, tmp_path):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    header, payload = _split(Path(path).read_bytes())
    assert header["format"] == FORMAT_VERSION and header["encoding"] == "npz"
    assert header["type"] == "skgru.GRUSequenceRegressor"
    document, arrays = _members(payload)
    assert document["root"]["class"] == "skgru.GRUSequenceRegressor"
    assert document["root"]["params"]["hidden_size"] == 6
    assert all(a.dtype != object for a in arrays.values()) and len(arrays) > 5


# ---------------------------------------------------- no pickle, no imports


def _refuse(*args, **kwargs):
    raise AssertionError("a safe load must not unpickle")


def test_a_pipeline_loads_with_pickle_and_torch_load_disabled(monkeypatch, tmp_path):
    X = _walks()
    pipe = Pipeline(
        [
            ("norm", MocapNormalizer()),
            ("gru", GRUSequenceRegressor(hidden_size=4, max_iter=2, random_state=0)),
        ]
    ).fit(X)
    path = save(pipe, tmp_path / "pipe.skgru")
    for name in ("loads", "load", "Unpickler"):
        monkeypatch.setattr(pickle, name, _refuse)
    monkeypatch.setattr(torch, "load", _refuse)
    loaded = load(path)
    monkeypatch.undo()
    np.testing.assert_array_equal(loaded.predict(X), pipe.predict(X))
    # The patches do bite: the pickle format cannot load under them.
    pickled = save(pipe, tmp_path / "pipe.pkl.skgru", format="pickle")
    monkeypatch.setattr(pickle, "load", _refuse)
    with pytest.raises(ValueError, match="cannot rebuild"):
        load(pickled, allow_pickle=True)


class _WritesAFile:
    """Unpickling this writes a file: what a hostile model file could do."""

    def __init__(self, target):
        self.target = str(target)

    def __reduce__(self):
        return (pathlib.Path.write_text, (pathlib.Path(self.target), "written"))


def _hostile_files(folder, target, good):
    good_header, good_payload = _split(good)
    evil = pickle.dumps(_WritesAFile(target))
    pickle_header = {**good_header, "encoding": "pickle"}
    # A document that is right in every way, but one array it refers to is
    # an object array: a pickle inside the archive.
    document, arrays = _members(good_payload)
    object_array = np.empty(2, dtype=object)
    object_array[0] = _WritesAFile(target)
    arrays[document["root"]["attributes"]["residual_std_"]["key"]] = object_array
    buffer = io.BytesIO()
    np.savez(buffer, model=np.frombuffer(json.dumps(document).encode(), dtype=np.uint8), **arrays)
    legacy = json.dumps(
        {"format": 1, "payload_bytes": len(evil), "sha256": hashlib.sha256(evil).hexdigest()}
    ).encode()
    files = {
        "pickle-format": _assemble(pickle_header, evil),
        "npz-announced": _assemble(good_header, evil),
        "object-array": _assemble(good_header, buffer.getvalue()),
        "legacy": MAGIC + len(legacy).to_bytes(4, "big") + legacy + evil,
    }
    paths = {}
    for name, data in files.items():
        paths[name] = folder / f"{name}.skgru"
        paths[name].write_bytes(data)
    return paths


def test_a_file_whose_payload_would_write_a_file_is_refused_and_writes_nothing(seqs, tmp_path):
    good = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    header, _ = _split(Path(good).read_bytes())
    target = tmp_path / "written.txt"
    paths = _hostile_files(tmp_path, target, Path(good).read_bytes())
    for name, path in paths.items():
        with pytest.raises(ValueError) as info:
            load(path)
        assert str(path) in str(info.value), name
        assert not target.exists(), name
        assert read_metadata(path) in ({}, header["metadata"]), name
        assert not target.exists(), name
    with pytest.raises(ValueError, match="allow_pickle=True"):
        load(paths["pickle-format"])
    # The payload is live: trusting the file runs it.
    load(paths["pickle-format"], allow_pickle=True)
    assert target.read_text() == "written"


def test_a_class_outside_the_allow_list_is_refused_without_importing_it(
    seqs, tmp_path, monkeypatch
):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    module = "skgru_test_module_that_must_not_be_imported"
    imported = []
    real_import = importlib.import_module
    monkeypatch.setattr(
        importlib, "import_module", lambda name, *a: imported.append(name) or real_import(name, *a)
    )

    def rename(document, arrays):
        document["root"]["class"] = f"{module}.Model"

    for where in ("document", "document and header"):
        crafted = _rewrite(path, rename, tmp_path / "crafted.skgru")
        if where == "document and header":
            header, payload = _split(crafted.read_bytes())
            crafted.write_bytes(_assemble({**header, "type": f"{module}.Model"}, payload))
        with pytest.raises(ValueError, match=module) as info:
            load(crafted)
        assert str(crafted) in str(info.value)
    assert module not in sys.modules and imported == []


def _set_in(document, keys, value):
    node = document
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value


ATTRS = ["root", "attributes"]
NETWORK = ATTRS + ["module_"]


@pytest.mark.parametrize(
    "keys, value, message",
    [
        (ATTRS + ["n_iter_"], {"type": "pickle", "data": "gASVAAAA"}, "unknown kind"),
        (ATTRS + ["n_iter_"], {"type": "float", "value": "1e999"}, "not a number"),
        (ATTRS + ["n_iter_"], {"type": "tuple", "items": [], "extra": 1}, "fields"),
        (ATTRS + ["predict"], 1, "would replace"),
        (ATTRS + ["__class__"], "x", "would replace"),
        # A class attribute: the rules that the parameters are checked by.
        (ATTRS + ["_parameter_constraints"], 1, "would replace"),
        (["root", "params", "no_such_parameter"], 1, "no_such_parameter"),
        (ATTRS + ["residual_std_"], {"type": "ndarray", "key": "a999"}, "does not hold"),
        (ATTRS + ["n_iter_"], {"type": "numpy_scalar", "dtype": "|O", "value": 1}, "dtype"),
        (ATTRS + ["n_iter_"], {"type": "numpy_scalar", "dtype": "<i8", "value": 2.5}, "holds"),
        (ATTRS + ["n_iter_"], {"type": "str_array", "shape": [3], "items": ["a"]}, "str"),
        (NETWORK + ["dtype"], "float16", "dtype"),
        (NETWORK + ["config", "os_system"], 1, "lacks"),
        (NETWORK + ["config", "hidden_size"], 10**7, "configuration needs"),
        # Layers cost time and memory to build even without storage.
        (NETWORK + ["config", "num_layers"], 10**9, "num_layers=1000000000 for 8 weight"),
        (NETWORK + ["config", "num_layers"], True, "num_layers=True for"),
        (["root", "params", "max_iter"], -1, "invalid parameter: The 'max_iter' parameter"),
        (ATTRS + ["n_features_in_"], 2, "do not fit together: n_features_in_=2 for a network"),
        (ATTRS + ["n_outputs_"], 7, "n_outputs_=7 for a network of 3"),
        (ATTRS + ["_target_type"], "nonsense", "an unknown type of target 'nonsense'"),
        # predict would give n_sequences * 3 values in one flat row.
        (ATTRS + ["_target_type"], "last_1d", "one target per sequence for a network of 3"),
        (NETWORK + ["state", "readout.bias"], 1.0, "not a tensor"),
        (["root"], [1, 2], "holds a None"),
    ],
)
def test_a_document_outside_the_format_is_a_value_error_naming_the_problem(
    keys, value, message, seqs, tmp_path
):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    crafted = _rewrite(path, lambda d, a: _set_in(d, keys, value), tmp_path / "bad.skgru")
    with pytest.raises(ValueError, match=message) as info:
        load(crafted)
    assert str(crafted) in str(info.value) and "intact" in str(info.value)


@pytest.mark.parametrize(
    "attribute, change, message",
    [
        ("residual_std_", lambda a: -a, "a residual_std_ that is not 3 values >= 0"),
        ("residual_std_", lambda a: np.concatenate([a, a]), "residual_std_ that is not 3"),
        ("residual_autocorrelation_", lambda a: a + 2.0, "residual_autocorrelation_ that is"),
        ("module_.readout.bias", lambda a: a.astype(np.int64), "is torch.int64, not torch"),
        ("module_.output_scale", lambda a: -a, "an output scale that is not positive"),
        ("module_.output_scale", lambda a: a * np.nan, "an output scale that is not positive"),
    ],
)
def test_fitted_arrays_that_do_not_fit_the_model_are_refused(
    attribute, change, message, seqs, tmp_path
):
    # Such a file would give deviations of the wrong sign or shape, not an error.
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")

    def edit(document, arrays):
        node = document["root"]["attributes"]
        for part in attribute.split(".", 1):
            node = node[part] if part in node else node["state"][part]
        arrays[node["key"]] = change(arrays[node["key"]])

    crafted = _rewrite(path, edit, tmp_path / "bad.skgru")
    with pytest.raises(ValueError, match=message) as info:
        load(crafted)
    assert "intact" in str(info.value)


@pytest.mark.parametrize(
    "attribute, value, message",
    [
        ("feature_columns_", np.array([2, 2, 2]), "not a split of the 5 input columns"),
        ("scale_", np.zeros(3), "scale_ is not 3 finite values above 0"),
        ("mean_", np.zeros(2), "mean_ is not 3 finite values"),
    ],
)
def test_a_normaliser_whose_columns_or_scales_do_not_fit_is_refused(
    attribute, value, message, tmp_path
):
    X = np.random.RandomState(0).normal(size=(3, 8, 5))
    X[..., [1, 3]] = 1.0  # constant: dropped
    path = save(MocapNormalizer().fit(X), tmp_path / "n.skgru")

    def edit(document, arrays):
        key = document["root"]["attributes"][attribute]["key"]
        arrays[key] = value.astype(arrays[key].dtype)

    with pytest.raises(ValueError, match=message):
        load(_rewrite(path, edit, tmp_path / "bad.skgru"))
    assert load(path).transform(X).shape == (3, 8, 3)


def test_a_pipeline_that_caches_in_a_folder_is_not_a_safe_file(seqs, tmp_path):
    # Its memory names a folder whose pickles joblib would read back.
    pipeline = Pipeline([("gru", _small(GRUSequenceRegressor, {}))], memory=str(tmp_path))
    pipeline.fit(seqs)
    with pytest.raises(TypeError, match="memory caches pickles in a folder; set memory=None"):
        save(pipeline, tmp_path / "p.skgru")
    path = save(pipeline.set_params(memory=None), tmp_path / "p.skgru")
    crafted = _rewrite(
        path, lambda d, a: _set_in(d, ["root", "params", "memory"], "/tmp"), tmp_path / "m.skgru"
    )
    with pytest.raises(ValueError, match="sets a Pipeline's memory"):
        load(crafted)


def _npy(array):
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _local_header(name, data):
    crc = zipfile.crc32(data)
    return (
        struct.pack(
            "<IHHHHHIIIHH", 0x04034B50, 20, 0, 0, 0, 0x21, crc, len(data), len(data), len(name), 0
        )
        + name
    )


def _directory_record(name, data, offset):
    crc = zipfile.crc32(data)
    return (
        struct.pack(
            "<IHHHHHHIIIHHHHHII",
            0x02014B50,
            20,
            20,
            0,
            0,
            0,
            0x21,
            crc,
            len(data),
            len(data),
            len(name),
            0,
            0,
            0,
            0,
            0,
            offset,
        )
        + name
    )


def test_archive_members_that_share_bytes_are_refused(seqs, tmp_path):
    # Each extra member's data holds the next member whole, local header and
    # all: every member reads back on its own, so a file of K bytes would
    # unpack into N * K bytes of arrays.
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    header, payload = _split(Path(path).read_bytes())
    document, arrays = _members(payload)
    chain = [f"a{len(arrays) + i}" for i in range(3)]
    document["root"]["attributes"]["junk_"] = [{"type": "ndarray", "key": k} for k in chain]
    text = json.dumps(document).encode("utf-8")
    members = [(b"model.npy", _npy(np.frombuffer(text, dtype=np.uint8)))]
    members += [(f"{k}.npy".encode(), _npy(v)) for k, v in arrays.items()]
    datas, inner = [], np.full(1000, 7, dtype=np.uint8)
    nested = b""
    for key in reversed(chain):
        data = _npy(np.frombuffer(nested, dtype=np.uint8)) if nested else _npy(inner)
        datas.insert(0, data)
        nested = _local_header(f"{key}.npy".encode(), data) + data
    archive, directory = bytearray(), bytearray()
    for name, data in members:
        directory += _directory_record(name, data, len(archive))
        archive += _local_header(name, data) + data
    names = [f"{key}.npy".encode() for key in chain]
    blocks = [len(_local_header(n, d)) + len(d) for n, d in zip(names, datas)]
    offsets = [len(archive)]
    for i in range(len(chain) - 1):
        # The next member's local header starts inside this member's data,
        # right after its .npy header.
        offsets.append(offsets[-1] + blocks[i] - blocks[i + 1])
    archive += nested
    for name, data, offset in zip(names, datas, offsets):
        directory += _directory_record(name, data, offset)
    count = len(members) + len(chain)
    archive_start = len(archive)
    archive += directory + struct.pack(
        "<IHHHHIIH", 0x06054B50, 0, 0, count, count, len(directory), archive_start, 0
    )
    crafted = tmp_path / "overlap.skgru"
    crafted.write_bytes(_assemble(header, bytes(archive)))
    with pytest.raises(ValueError, match="its .npz archive has members that overlap"):
        load(crafted)


@pytest.mark.parametrize(
    "raw",
    [
        b'{"format": 2, "format": 2}',
        b'{"format": true}',
        b"[" * 5000 + b"]" * 5000,
        b'{"format": ' + b"9" * 5000 + b"}",
        b'{"format": 1, "encoding": "npz"}',
    ],
    ids=["repeated-key", "bool-format", "deep", "long-number", "npz-in-format-1"],
)
def test_a_header_outside_the_format_is_corrupt_naming_the_file(raw, seqs, tmp_path):
    path = tmp_path / "bad.skgru"
    path.write_bytes(MAGIC + len(raw).to_bytes(4, "big") + raw + hashlib.sha256(raw).digest())
    for read in (load, read_metadata):
        with pytest.raises(ValueError, match="is corrupt: its skgru header") as info:
            read(path)
        assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "change",
    ["extra-array", "object-document", "compressed", "foreign-member", "not-a-zip", "nan-constant"],
)
def test_an_archive_outside_the_format_is_a_value_error(change, seqs, tmp_path):
    path = save(_small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru")
    header, payload = _split(Path(path).read_bytes())
    document, arrays = _members(payload)
    if change == "extra-array":
        payload = _payload(document, arrays, a999=np.zeros(3))
    elif change == "object-document":
        buffer = io.BytesIO()
        np.savez(buffer, model=np.array([document], dtype=object), **arrays)
        payload = buffer.getvalue()
    elif change in ("compressed", "foreign-member"):
        buffer = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(payload)) as source, zipfile.ZipFile(buffer, "w") as out:
            for info in source.infolist():
                kind = zipfile.ZIP_DEFLATED if change == "compressed" else zipfile.ZIP_STORED
                out.writestr(info.filename, source.read(info), compress_type=kind)
            if change == "foreign-member":
                out.writestr("run_me.py", "print('hello')")
        payload = buffer.getvalue()
    elif change == "not-a-zip":
        payload = b"\x93NUMPY" + payload
    else:
        # json.dumps writes NaN, which is not JSON.
        document["root"]["attributes"]["n_iter_"] = float("nan")
        payload = _payload(document, arrays)
    bad = tmp_path / "bad.skgru"
    bad.write_bytes(_assemble(header, payload))
    with pytest.raises(ValueError, match="intact but is not a model") as info:
        load(bad)
    assert str(bad) in str(info.value)


# ------------------------------------------------- what the format refuses


@pytest.mark.parametrize(
    "make, named",
    [
        (
            lambda: GRUSequenceRegressor(
                hidden_size=3, max_iter=1, random_state=np.random.RandomState(0)
            ),
            "random_state",
        ),
        (
            lambda: Pipeline(
                [
                    ("scale", StandardScaler()),
                    ("gru", GRUSequenceRegressor(hidden_size=3, max_iter=1)),
                ]
            ),
            "'scale'.*StandardScaler",
        ),
        (
            lambda: Pipeline(
                [
                    ("norm", MocapNormalizer(initial_position=np.zeros(2))),
                    ("gru", GRUSequenceRegressor(hidden_size=3, max_iter=1)),
                ]
            ),
            "initial_position.*ndarray",
        ),
        (
            lambda: GridSearchCV(
                GRUSequenceRegressor(hidden_size=3, max_iter=1), {"hidden_size": [2]}, cv=2
            ),
            "GridSearchCV",
        ),
        (
            lambda: type("MyRegressor", (GRUSequenceRegressor,), {})(hidden_size=3, max_iter=1),
            "MyRegressor",
        ),
    ],
)
def test_what_the_safe_format_cannot_hold_is_refused_at_save_time(make, named, tmp_path):
    # Refused before anything is fitted or written.
    model = make()
    path = tmp_path / "m.skgru"
    with pytest.raises(TypeError, match=named) as info:
        save(model, path)
    assert "format='pickle'" in str(info.value) and "joblib" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_an_attribute_of_another_type_is_refused_naming_it(seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    model.callback_ = print
    with pytest.raises(TypeError, match=r"GRUSequenceRegressor\.callback_"):
        save(model, tmp_path / "m.skgru")
    model.callback_ = {"when": [1, (2, np.float32(0.5))], 3: None}
    loaded = load(save(model, tmp_path / "m.skgru"))
    assert loaded.callback_ == model.callback_
    assert type(loaded.callback_["when"][1][1]) is np.float32


def test_the_pickle_format_holds_what_the_safe_one_cannot(tmp_path):
    model = GRUSequenceRegressor(
        hidden_size=3, max_iter=1, random_state=np.random.RandomState(0)
    ).fit(_walks())
    path = save(model, tmp_path / "m.skgru", format="pickle")
    with pytest.raises(ValueError, match="holds a pickle.*allow_pickle=True") as info:
        load(path)
    assert str(path) in str(info.value)
    loaded = load(path, allow_pickle=True)
    np.testing.assert_array_equal(loaded.predict(_walks()), model.predict(_walks()))
    with pytest.raises(InvalidParameterError, match="format"):
        save(model, path, format="json")


def test_old_pickle_files_load_only_when_trusted(seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    path = _legacy_file(model, tmp_path / "old.skgru")
    with pytest.raises(ValueError, match="holds a pickle.*allow_pickle=True") as info:
        load(path)
    assert str(path) in str(info.value)
    np.testing.assert_array_equal(load(path, allow_pickle=True).predict(seqs), model.predict(seqs))
    assert read_metadata(path) == {}
    with pytest.raises(InvalidParameterError, match="allow_pickle"):
        load(path, allow_pickle="yes")


# --------------------------------------------------------------- metadata


METADATA = {
    "frame_rate": 120.0,
    "skeleton": {"joints": ["root", "lhip"], "offsets": [[0, 0, 0], [1.5, -2, 0.25]]},
    "channels": ("rx", "ry"),
    "units": None,
    "mirrored": False,
}


@pytest.mark.parametrize("format", ["safe", "pickle"])
def test_metadata_is_kept_in_both_formats(format, seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    path = save(model, tmp_path / "m.skgru", format=format, metadata=METADATA)
    assert read_metadata(path) == {**METADATA, "channels": ["rx", "ry"]}
    assert read_metadata(save(model, tmp_path / "none.skgru", format=format)) == {}
    loaded = load(path, allow_pickle=format == "pickle")
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))


@pytest.mark.parametrize(
    "metadata, error, message",
    [
        ({"frames": np.int64(3)}, TypeError, r"metadata\['frames'\].*numpy.int64"),
        ({"offsets": np.zeros(3)}, TypeError, r"metadata\['offsets'\].*tolist"),
        ({"rate": [1.0, float("nan")]}, ValueError, r"metadata\['rate'\]\[1\] is nan"),
        ({3: "three"}, TypeError, "key 3"),
        ({"big": "x" * 600_000}, ValueError, "metadata takes"),
        (["a"], InvalidParameterError, "metadata"),
    ],
)
def test_metadata_that_json_cannot_hold_is_refused(metadata, error, message, seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    with pytest.raises(error, match=message):
        save(model, tmp_path / "m.skgru", metadata=metadata)
    assert list(tmp_path.iterdir()) == []


def test_read_metadata_verifies_the_file(seqs, tmp_path):
    path = save(
        _small(GRUSequenceRegressor, {}).fit(seqs), tmp_path / "m.skgru", metadata={"fps": 30}
    )
    data = bytearray(Path(path).read_bytes())
    data[-5] ^= 1
    damaged = tmp_path / "damaged.skgru"
    damaged.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="corrupt"):
        read_metadata(damaged)
    with pytest.raises(ValueError, match="no such file"):
        read_metadata(tmp_path / "missing.skgru")
    with pytest.raises(ValueError, match="it is a folder, not a model file"):
        read_metadata(tmp_path)


# ------------------------------------------ damaged files, property-based


@pytest.fixture(scope="module")
def saved_bytes(tmp_path_factory):
    model = _small(GRUSequenceRegressor, {}, max_iter=2).fit(
        np.random.RandomState(0).normal(size=(6, 9, 3))
    )
    path = tmp_path_factory.mktemp("saved") / "m.skgru"
    return Path(save(model, path, metadata={"fps": 30})).read_bytes()


PROPERTY = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


def _load_bytes(data, tmp_path):
    path = tmp_path / "damaged.skgru"
    path.write_bytes(data)
    with pytest.raises(ValueError) as info:
        load(path)
    assert str(path) in str(info.value)
    return str(info.value)


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_every_truncation_is_a_value_error(saved_bytes, tmp_path, data):
    cut = data.draw(st.integers(0, len(saved_bytes) - 1))
    assert "is truncated" in _load_bytes(saved_bytes[:cut], tmp_path)


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_every_flipped_byte_is_a_value_error(saved_bytes, tmp_path, data):
    # Positions in the header are drawn as often as those in the payload.
    header_end = len(MAGIC) + 4 + len(json.dumps(_split(saved_bytes)[0])) + 32
    where = data.draw(st.one_of(st.integers(0, header_end), st.integers(0, len(saved_bytes) - 1)))
    where = min(where, len(saved_bytes) - 1)
    mask = data.draw(st.integers(1, 255))
    damaged = bytearray(saved_bytes)
    damaged[where] ^= mask
    message = _load_bytes(bytes(damaged), tmp_path)
    assert any(word in message for word in ("corrupt", "truncated", "not a model file"))


_FIELD_VALUES = {
    "format": st.integers(-3, 10**6).filter(lambda n: n != FORMAT_VERSION),
    "payload_bytes": st.one_of(st.integers(-10, 10**12), st.text(max_size=5), st.none()),
    "sha256": st.text(max_size=70),
    "encoding": st.text(max_size=10).filter(lambda s: s != "npz"),
    "type": st.text(max_size=40),
    "metadata": st.one_of(st.integers(), st.lists(st.integers(), max_size=3)),
    "skgru_version": st.integers(),
}


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_every_altered_header_is_a_value_error(saved_bytes, tmp_path, data):
    header, payload = _split(saved_bytes)
    resign = data.draw(st.booleans(), label="header checksum recomputed")
    action = data.draw(st.sampled_from(["change", "remove", "add"]))
    field = data.draw(st.sampled_from(sorted(_FIELD_VALUES)))
    altered = dict(header)
    if action == "change":
        altered[field] = data.draw(_FIELD_VALUES[field].filter(lambda v: v != header[field]))
    elif action == "remove":
        del altered[field]
    else:
        altered[data.draw(st.text(min_size=1, max_size=8).filter(lambda k: k not in header))] = 0
    message = _load_bytes(_assemble(altered, payload, resign=resign, fix_payload=False), tmp_path)
    if not resign and altered.get("format") == FORMAT_VERSION:
        assert "header does not match the header checksum" in message


# ------------------------------------- moved: damaged files, the container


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
        "header": bytes(data[: len(MAGIC)])
        + (10**6).to_bytes(4, "big")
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
    for read in (load, read_metadata):
        with pytest.raises(
            TypeError, match=f"'path' parameter of {read.__name__} must be .*'str'.*PathLike"
        ):
            read(3)
    with pytest.raises(ValueError, match="folder .* does not exist"):
        save(model, tmp_path / "nowhere" / "model.skgru")


def test_a_path_that_names_no_file_is_refused_before_anything_is_written(saved, tmp_path):
    model, path = saved
    folder = tmp_path / "folder"
    folder.mkdir()
    for where in (folder, f"{folder}/", str(tmp_path) + "/new/"):
        with pytest.raises(ValueError, match="it names a folder, not a file"):
            save(model, where)
    with pytest.raises(ValueError, match="the path names no file"):
        save(model, "")
    assert list(folder.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == [
        "folder",
        "model.skgru",
    ]


def test_a_model_with_numpy_integer_parameters_loads_from_its_file(seqs, tmp_path):
    # As GridSearchCV leaves them on its best estimator.
    model = _small(
        GRUSequenceRegressor,
        {},
        hidden_size=np.int64(4),
        num_layers=np.int64(2),
        reset_after=np.bool_(False),
    ).fit(seqs)
    same = load(save(model, tmp_path / "numpy.skgru"))
    np.testing.assert_array_equal(same.predict(seqs), model.predict(seqs))


def test_a_file_from_a_newer_format_asks_for_an_upgrade(saved, tmp_path):
    _, path = saved
    data = open(path, "rb").read()
    header, payload = _split(data)
    newer = _assemble({**header, "format": FORMAT_VERSION + 1}, payload)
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
    # The partial file of a save is hidden beside its destination.
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_save_to_a_link_writes_its_target(saved, tmp_path):
    model, _ = saved
    target = tmp_path / "models" / "current.skgru"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "link.skgru"
    link.symlink_to(target)
    save(model, link)
    assert link.is_symlink() and link.resolve() == target.resolve()
    np.testing.assert_array_equal(load(target).residual_std_, model.residual_std_)
    assert _leftovers(tmp_path) == [] and _leftovers(target.parent) == []


def test_a_file_name_near_the_limit_saves(saved, tmp_path):
    # The partial file's name is not longer than the file system allows
    # (255 bytes) for a destination that is within it.
    model, _ = saved
    long = tmp_path / ("m" * 240 + ".skgru")
    load(save(model, long))
    assert _leftovers(tmp_path) == []


def test_a_save_over_a_file_keeps_its_permissions(saved, tmp_path):
    model, path = saved
    copy = tmp_path / "private.skgru"
    save(model, copy)
    os.chmod(copy, 0o600)
    save(model, copy)
    assert stat.S_IMODE(os.stat(copy).st_mode) == 0o600
    assert _leftovers(tmp_path) == []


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


# ------------------------------------------------ moved: fresh process, versions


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


@pytest.mark.slow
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
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    got = np.load(tmp_path / "predictions.npz")
    assert sorted(got.files) == sorted(expected)
    for key, value in expected.items():
        np.testing.assert_array_equal(got[key], value, err_msg=key)


def test_the_version_warning_is_public_and_keeps_its_old_import_path():
    import skgru._base
    import skgru._saved_version
    import skgru.exceptions

    assert skgru.exceptions.VersionMismatchWarning is VersionMismatchWarning
    assert skgru._base.VersionMismatchWarning is VersionMismatchWarning
    assert skgru._saved_version.VersionMismatchWarning is VersionMismatchWarning
    assert issubclass(VersionMismatchWarning, UserWarning)
    assert "VersionMismatchWarning" in skgru.exceptions.__all__


def _referenced_only(document, arrays):
    """Drop the arrays that an edit left no node referring to."""
    used = set(re.findall(r'"key": "(a\d+)"', json.dumps(document)))
    for key in set(arrays) - used:
        del arrays[key]


@pytest.mark.parametrize(
    "kind, part, name, value, message",
    [
        ("ensemble", "attributes", "estimators_", [1, 2], "estimators_ is not a list of skgru"),
        ("ensemble", "attributes", "estimators_", [], "estimators_ is not a list of skgru"),
        ("ensemble", "attributes", "seeds_", "x", "seeds_ is not 2 integer seeds"),
        (
            "pipeline",
            "params",
            "steps",
            [{"type": "tuple", "items": ["a", 1]}],
            "has a step that is not an estimator",
        ),
        (
            "pipeline",
            "params",
            "steps",
            [{"type": "tuple", "items": ["a", "passthrough"]}],
            "ends in a step that is not an estimator",
        ),
        ("pipeline", "params", "steps", [], "steps that are not \\(name, estimator\\) pairs"),
    ],
)
def test_ensembles_and_pipelines_that_do_not_fit_together_are_refused(
    kind, part, name, value, message, seqs, tmp_path
):
    # Such files loaded, and failed later in predict with an AttributeError.
    path = save(_fitted_models(seqs)[kind], tmp_path / "m.skgru")

    def edit(document, arrays):
        document["root"][part][name] = value
        _referenced_only(document, arrays)

    crafted = _rewrite(path, edit, tmp_path / "bad.skgru")
    with pytest.raises(ValueError, match=message) as info:
        load(crafted)
    assert "intact" in str(info.value)


def test_an_ensemble_whose_parameters_changed_after_its_fit_loads(seqs, tmp_path):
    # n_estimators and the template may change after a fit without changing
    # what was fitted: such a model is saved and loaded as it is.
    ensemble = _fitted_models(seqs)["ensemble"]
    ensemble.set_params(n_estimators=5, estimator=TanhSequenceRegressor())
    loaded = load(save(ensemble, tmp_path / "m.skgru"))
    np.testing.assert_array_equal(loaded.predict(seqs), ensemble.predict(seqs))


def _running_version(monkeypatch, version):
    monkeypatch.setattr("skgru._saved_version.__version__", version)
    monkeypatch.setattr("skgru.persistence.__version__", version)


def _fitted_models(seqs):
    from skgru import SeedEnsembleRegressor

    member = _small(GRUSequenceRegressor, {}, max_iter=2)
    return {
        "regressor": _small(GRUSequenceRegressor, {}).fit(seqs),
        "normalizer": MocapNormalizer().fit(seqs),
        "pipeline": Pipeline([("n", MocapNormalizer()), ("g", clone(member))]).fit(seqs),
        "ensemble": SeedEnsembleRegressor(member, n_estimators=2, random_state=0).fit(seqs),
    }


@pytest.mark.parametrize("format", ["safe", "pickle"])
@pytest.mark.parametrize("kind", ["regressor", "normalizer", "pipeline", "ensemble"])
def test_loading_a_file_saved_by_another_version_warns_once(
    format, kind, seqs, tmp_path, monkeypatch
):
    model = _fitted_models(seqs)[kind]
    path = save(model, tmp_path / "model.skgru", format=format)
    _running_version(monkeypatch, "9.9.9")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        loaded = load(path, allow_pickle=True)
    mismatches = [w for w in caught if issubclass(w.category, VersionMismatchWarning)]
    assert len(mismatches) == 1 and "9.9.9" in str(mismatches[0].message)
    answer = loaded.transform(seqs) if kind == "normalizer" else loaded.predict(seqs)
    expected = model.transform(seqs) if kind == "normalizer" else model.predict(seqs)
    np.testing.assert_array_equal(answer, expected)
    with warnings.catch_warnings():
        warnings.simplefilter("error", VersionMismatchWarning)
        monkeypatch.undo()
        load(path, allow_pickle=True)


@pytest.mark.parametrize("kind", ["normalizer", "ensemble"])
def test_a_pickle_of_another_version_warns(kind, seqs, monkeypatch):
    model = _fitted_models(seqs)[kind]
    _running_version(monkeypatch, "0.0.1")
    blob = pickle.dumps(model)
    monkeypatch.undo()
    with pytest.warns(VersionMismatchWarning, match="saved by skgru 0.0.1"):
        pickle.loads(blob)


def test_a_file_whose_estimators_recorded_no_version_warns_from_its_header(
    seqs, tmp_path, monkeypatch
):
    # Normalisers saved before 0.2.0 recorded no version of their own.
    normalizer = MocapNormalizer().fit(seqs)
    monkeypatch.setattr("skgru.persistence.__version__", "0.1.0")
    monkeypatch.setattr("skgru._saved_version.stamped", lambda state: state)
    path = save(normalizer, tmp_path / "old.skgru")
    monkeypatch.undo()
    with pytest.warns(VersionMismatchWarning, match="saved by skgru 0.1.0"):
        load(path)


def test_a_model_saved_from_a_gpu_loads_on_the_cpu(seqs, tmp_path, monkeypatch):
    """The safe format stores what pickling stores: CPU tensors, moments included.

    Without CUDA, the model is made to report a CUDA device, as in test_gpu.
    """
    model = _small(GRUSequenceRegressor, {}).fit(seqs)
    monkeypatch.setattr(devices, "module_device", lambda m: torch.device("cuda", 0))
    path = save(model.set_params(device="cuda"), tmp_path / "m.skgru")
    monkeypatch.undo()
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = load(path)
    assert devices.module_device(loaded.module_).type == "cpu" and loaded.device == "cuda"
    moments = [v for s in loaded._optimizer_state["state"].values() for v in s.values()]
    assert moments and all(v.device.type == "cpu" for v in moments)
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))
    # It goes on from its moments as the model it was saved from does.
    loaded.set_params(device="cpu", warm_start=True).fit(seqs)
    model.set_params(device="cpu", warm_start=True).fit(seqs)
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))


# ----------------------------------------- moved: pickle and joblib themselves


@pytest.mark.parametrize("make", ALL_MODELS)
def test_pickle_and_joblib_round_trips_are_bit_identical(make, seqs, tmp_path):
    model = make(**FAST).fit(seqs)
    pred, frames = model.predict(seqs), model.sample(seqs, 6)
    noisy = model.sample(seqs, 6, noise_scale=0.5, random_state=3)
    for loaded in (
        pickle.loads(pickle.dumps(model)),
        joblib.load(joblib.dump(model, tmp_path / "model.joblib")[0]),
    ):
        np.testing.assert_array_equal(loaded.predict(seqs), pred)
        np.testing.assert_array_equal(loaded.sample(seqs, 6), frames)
        np.testing.assert_array_equal(
            loaded.sample(seqs, 6, noise_scale=0.5, random_state=3), noisy
        )


def test_a_model_saved_for_cuda_loads_and_predicts_without_cuda(seqs, monkeypatch):
    model = GRUSequenceRegressor(**FAST).fit(seqs)
    pred = model.predict(seqs)
    model.set_params(device="cuda")
    blob = pickle.dumps(model)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    loaded = pickle.loads(blob)
    assert devices.module_device(loaded.module_).type == "cpu"
    np.testing.assert_array_equal(loaded.predict(seqs), pred)


def test_loading_a_pickle_from_another_version_warns(seqs):
    model = GRUSequenceRegressor(**FAST).fit(seqs)
    state = model.__getstate__()
    assert state["_skgru_version"]
    state["_skgru_version"] = "0.0.0-old"
    fresh = GRUSequenceRegressor.__new__(GRUSequenceRegressor)
    with pytest.warns(VersionMismatchWarning, match="0.0.0-old"):
        fresh.__setstate__(state)
    np.testing.assert_array_equal(fresh.predict(seqs), model.predict(seqs))
    with warnings.catch_warnings():
        warnings.simplefilter("error", VersionMismatchWarning)
        pickle.loads(pickle.dumps(model))


def test_joblib_round_trip_of_a_fittedsmall_mocap_pipeline(walk_windows, tmp_path):
    windows, ragged = walk_windows
    pipe = small_mocap_pipeline().fit(ragged)
    path = tmp_path / "pipe.joblib"
    joblib.dump(pipe, path)
    loaded = joblib.load(path)
    for a, b in zip(loaded.predict(ragged), pipe.predict(ragged)):
        np.testing.assert_array_equal(a, b)
    seed = pipe["norm"].transform(windows[:2])
    np.testing.assert_array_equal(loaded["gru"].sample(seed, 7), pipe["gru"].sample(seed, 7))


def test_safe_round_trip_of_a_pipeline_fitted_on_the_mit_data(walk_windows, tmp_path):
    windows, ragged = walk_windows
    pipe = small_mocap_pipeline().fit(ragged)
    loaded = _round_trip(pipe, tmp_path / "pipe.skgru")
    for a, b in zip(loaded.predict(ragged), pipe.predict(ragged)):
        np.testing.assert_array_equal(a, b)
    assert loaded.score(windows) == pipe.score(windows)
    seed = pipe["norm"].transform(windows[:2])
    np.testing.assert_array_equal(loaded["gru"].sample(seed, 7), pipe["gru"].sample(seed, 7))


# ------------------------------------------- parameters newer than the file


@pytest.mark.parametrize("cls", [GRUSequenceRegressor, TanhSequenceRegressor])
def test_a_pickle_saved_before_ema_momentum_loads_as_it_was_trained(cls, seqs):
    # Such a model predicted with independent errors, the one error model then.
    model = _small(cls, {"error_model": "independent"}).fit(seqs)
    state = model.__getstate__()
    # What a model pickled before the parameters existed holds.
    del state["ema_momentum"], state["rollout_weight"], state["rollout_noise_scale"]
    del state["rollout_noise_correlation"], state["error_model"]
    old = cls.__new__(cls)
    old.__setstate__(state)
    assert old.get_params()["ema_momentum"] == 0.0
    assert old.get_params()["rollout_weight"] == 1.0
    assert old.get_params()["rollout_noise_scale"] == 0.0
    assert old.get_params()["rollout_noise_correlation"] == 0.0
    assert old.get_params()["error_model"] == "independent"
    np.testing.assert_array_equal(old.predict(seqs), model.predict(seqs))
    assert cls().ema_momentum == 0.995  # a new model has the new default


@pytest.mark.parametrize(
    "parameter, value, attribute, config_key, default",
    [
        # Then a Gaussian network added its change to the input itself.
        ("mean_reversion", 0.0, "mean_reversion_", "mean_reversion", "auto"),
        # Then a Gaussian network's deviations were its own.
        ("calibrate_std", False, "std_scale_", "calibrated_std", False),
    ],
)
def test_a_safe_file_written_before_a_network_option_loads_as_it_was_trained(
    seqs, tmp_path, parameter, value, attribute, config_key, default
):
    model = _small(GRUSequenceRegressor, {}, loss="gaussian", **{parameter: value}).fit(seqs)
    path = save(model, tmp_path / "m.skgru")

    def drop(document, arrays):
        del document["root"]["params"][parameter]
        del document["root"]["attributes"][attribute]
        del document["root"]["attributes"]["module_"]["config"][config_key]

    loaded = load(_rewrite(path, drop, tmp_path / "old.skgru"))
    assert loaded.get_params()[parameter] == value
    assert getattr(loaded, attribute) == getattr(model, attribute)
    assert loaded.module_.config[config_key] == value
    for got, expected in zip(
        loaded.predict(seqs, return_std=True), model.predict(seqs, return_std=True)
    ):
        np.testing.assert_array_equal(got, expected)
    assert GRUSequenceRegressor().get_params()[parameter] == default  # a new model's


def test_a_safe_file_written_before_ema_momentum_loads_as_it_was_trained(seqs, tmp_path):
    model = _small(GRUSequenceRegressor, {"error_model": "independent"}).fit(seqs)
    path = save(model, tmp_path / "m.skgru")

    def drop(document, arrays):
        for name in ("ema_momentum", "error_model", "rollout_noise_correlation"):
            del document["root"]["params"][name]

    loaded = load(_rewrite(path, drop, tmp_path / "old.skgru"))
    assert loaded.ema_momentum == 0.0
    assert loaded.error_model == "independent"
    assert loaded.rollout_noise_correlation == 0.0
    assert load(path).ema_momentum == 0.995
    np.testing.assert_array_equal(loaded.predict(seqs), model.predict(seqs))
