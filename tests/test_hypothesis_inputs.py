"""Input that tries to break skgru: property-based tests over X and y.

Every public call (fit, predict, score, sample; transform, inverse_transform
and fit of the normalizer) is fed inputs drawn by hypothesis over the
structures users send: 2D, 3D and ragged lists, empty and length-one
sequences, NaN and inf placed anywhere, huge and tiny magnitudes, int,
float16/32/64, object, bool and complex dtypes, Fortran order, strided and reversed views,
read-only and memory-mapped arrays, nested lists and pandas frames, and
things that are not arrays at all. The property, for every call:

* it returns a finite result of exactly the expected shape, or
* it raises ValueError or TypeError with a message, naming NaN/inf when the
  input has them and the number of features when the width is wrong;
* clean input of moderate magnitude never raises; non-finite input never
  passes silently.

Each property counts its examples and outcomes, prints them, and checks that
both outcomes occurred, so a strategy that only ever produces errors (or
never does) fails instead of passing vacuously.
"""

import copy
import itertools
import os
import random
import shutil
import tempfile
import warnings
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pytest
from conftest import MODEL_FACTORIES
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sklearn.exceptions import NotFittedError

from skgru.preprocessing import MocapNormalizer

pytestmark = [
    pytest.mark.slow,
    # Random roots are upside down in some frames: fit warns of them, as it should.
    pytest.mark.filterwarnings("ignore:root_transform=True:UserWarning"),
]

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

CELLS = {p.id: p.values[0] for p in MODEL_FACTORIES}
TINY = dict(hidden_size=2, max_iter=1, random_state=0)
N_FEATURES = 3

# Magnitudes: ordinary, tiny (down to subnormal) and huge (up to the float64
# limit). Values of ordinary or tiny magnitude must always work.
MODERATE = (1.0, 1e-3, 1e-30, 1e-300, 1e-310)
HUGE = (1e30, 1e150, 1e300, 1.7e308)
DTYPES = (
    "float64",
    "float32",
    "float16",
    "int64",
    "int32",
    "uint8",
    "bool",
    "object",
    "complex128",
)
FAMILIES = {
    "3d": (
        "3d",
        "3d-fortran",
        "3d-readonly",
        "3d-memmap",
        "3d-strided",
        "3d-reversed",
        "3d-nested",
    ),
    "list": (
        "list",
        "tuple",
        "list-fortran",
        "list-readonly",
        "list-frames",
        "list-nested",
        "list-memmap",
        "list-reversed",
    ),
    "2d": ("2d", "2d-fortran", "2d-readonly", "2d-memmap", "2d-frame", "2d-reversed", "2d-nested"),
}
NOT_ARRAYS = ("1d", "4d", "scalar", "none", "string", "dict", "empty-list", "list-of-1d-and-2d")


# ------------------------------------------------------------------ recipes


@dataclass
class Recipe:
    """How to build one input: the values, their dtype, their container."""

    family: str  # "3d", "list", "2d" or "bad"
    container: str
    values: list  # one (length, n_features) float64 array per sequence
    n_features: int
    dtype: str
    scale: float
    junk: str = "none"  # object dtype only: "none", "None" or "string"
    poison: list = field(default_factory=list)

    @property
    def n_sequences(self):
        return len(self.values)

    @property
    def lengths(self):
        return np.array([len(v) for v in self.values], dtype=int)


@st.composite
def recipes(draw, n_features=None, families=("3d", "list", "2d", "bad"), clean=False):
    """A recipe for an input; ``clean`` only valid ones (at most the container varies).

    ``clean`` input is 3D, a list or 2D, float64 or float32, of moderate
    magnitude, finite, with ``n_features`` features (if given) and every
    sequence at least one step long.
    """
    # The categorical choices (container, dtype, magnitude, poison) come from
    # a drawn seed: hypothesis favours the first entries of sampled_from so
    # strongly that huge magnitudes or rare dtypes would hardly ever be tried.
    # Weighted towards input that should work, so that both outcomes occur.
    pick = random.Random(draw(st.integers(0, 2**32 - 1)))
    weighted = ("3d",) * 3 + ("list",) * 3 + ("2d",) * 2 + ("bad",)
    if clean:
        families = tuple(f for f in families if f != "bad")
    family = pick.choice([f for f in weighted if f in families])
    if family == "bad":
        container = pick.choice(NOT_ARRAYS)
    else:
        container = pick.choice(FAMILIES[family])
    width = st.one_of(st.integers(1, 4), st.integers(1, 4), st.integers(0, 4))
    if n_features is not None:
        width = st.one_of(st.just(n_features), st.just(n_features), width)
    if clean:
        width = st.just(n_features) if n_features is not None else st.integers(1, 4)
    d = draw(width)
    n = draw(
        st.one_of(st.integers(1, 4), st.integers(1, 4), st.integers(0, 4))
        if not clean
        else st.integers(1, 4)
    )
    length = st.one_of(st.integers(2, 6), st.integers(2, 6), st.integers(0, 6))
    if clean:
        length = st.integers(1, 6)
    if family == "list":
        lengths = draw(st.lists(length, min_size=n, max_size=n))
    elif family == "2d":
        lengths = [1] * n
    else:
        lengths = [draw(length)] * n
    values = [
        # fill=nothing() draws every element: the default fill would make most
        # channels constant, which hides what the spread of values exercises.
        draw(
            hnp.arrays(
                np.float64, (length, d), elements=st.floats(-1, 1, width=64), fill=st.nothing()
            )
        )
        for length in lengths
    ]
    cells = [(i, t, f) for i, length in enumerate(lengths) for t in range(length) for f in range(d)]
    poison = []
    if cells and pick.random() < 0.2 and not clean:
        poison = [
            (pick.choice(cells), pick.choice([np.nan, np.inf, -np.inf]))
            for _ in range(pick.randint(1, 3))
        ]
    dtype = pick.choice(
        ("float64",) * 4 + ("float32",) * 2 + DTYPES if not clean else ("float64", "float32")
    )
    scale = pick.choice(MODERATE + (1.0,) * 3 + HUGE if not clean else MODERATE + (1.0,) * 3)
    junk = pick.choice(["none", "None", "string"]) if dtype == "object" else "none"
    return Recipe(family, container, values, d, dtype, scale, junk, poison)


def _typed(values, recipe):
    """``values`` (float64) scaled, poisoned and cast to the recipe's dtype."""
    with np.errstate(all="ignore"):
        a = values * recipe.scale
        dtype = np.dtype(recipe.dtype)
        if dtype.kind in "iu":
            info = np.iinfo(dtype)
            a = np.clip(np.round(a * 100), info.min, info.max).astype(dtype)
        elif dtype.kind == "b":
            a = a > 0
        elif dtype.kind == "O":
            a = a.astype(object)
        else:
            a = a.astype(dtype)
    return a


def build(recipe, folder):
    """Materialise ``recipe``: the input, and the float64 values it stands for."""
    arrays = []
    for i, v in enumerate(recipe.values):
        v = v.copy()
        for (j, t, f), bad in recipe.poison:
            if j == i:
                v[t, f] = bad
        arrays.append(_typed(v, recipe))
    # Ints and bools cannot hold NaN or inf: their poison never lands.
    real = (
        None
        if recipe.dtype == "complex128"
        else [a.astype(np.float64) for a in arrays if a.dtype != object]
    )
    if recipe.dtype == "object" and recipe.junk != "none" and any(a.size for a in arrays):
        first = next(a for a in arrays if a.size)
        first.flat[0] = None if recipe.junk == "None" else "a string"
    if recipe.dtype == "object":
        real = [np.array(a, dtype=object) for a in arrays]
        real = [np.where(np.equal(a, None), np.nan, a) if a.size else a for a in real]
        try:
            real = [a.astype(np.float64) for a in real]
        except (TypeError, ValueError):
            real = None
    X = _container(recipe, arrays, folder)
    return X, real


_MEMMAP_NAMES = itertools.count()


def _memmap(a, folder):
    # np.memmap cannot map an empty file or hold Python objects.
    if a.size == 0 or a.dtype == object:
        return a
    path = os.path.join(folder, f"{next(_MEMMAP_NAMES)}.dat")
    m = np.memmap(path, dtype=a.dtype, mode="w+", shape=a.shape)
    m[...] = a
    m.flush()
    return np.memmap(path, dtype=a.dtype, mode="r", shape=a.shape)


def _readonly(a):
    a = a.copy()
    a.setflags(write=False)
    return a


def _strided(a):
    wide = np.repeat(a, 2, axis=-1)
    return wide[..., ::2]


def _reversed(a, axis):
    """The same values, stored backwards along ``axis`` (a view of negative stride)."""
    return np.flip(np.flip(a, axis).copy(), axis)


def _container(recipe, arrays, folder):
    c, d = recipe.container, recipe.n_features
    dtype = arrays[0].dtype if arrays else np.dtype(recipe.dtype)
    if recipe.family == "3d":
        T = len(recipe.values[0]) if recipe.values else 0
        a = np.stack(arrays) if arrays else np.zeros((0, T, d), dtype=dtype)
        return {
            "3d": lambda: a,
            "3d-fortran": lambda: np.asfortranarray(a),
            "3d-readonly": lambda: _readonly(a),
            "3d-memmap": lambda: _memmap(a, folder),
            "3d-strided": lambda: _strided(a),
            "3d-reversed": lambda: _reversed(a, 1),
            "3d-nested": lambda: a.tolist(),
        }[c]()
    if recipe.family == "2d":
        a = np.concatenate(arrays) if arrays else np.zeros((0, d), dtype=dtype)
        return {
            "2d": lambda: a,
            "2d-fortran": lambda: np.asfortranarray(a),
            "2d-readonly": lambda: _readonly(a),
            "2d-memmap": lambda: _memmap(a, folder),
            "2d-frame": lambda: pd.DataFrame(a, columns=[f"c{j}" for j in range(d)]),
            "2d-reversed": lambda: _reversed(a, 0),
            "2d-nested": lambda: a.tolist(),
        }[c]()
    if recipe.family == "list":
        return {
            "list": lambda: list(arrays),
            "tuple": lambda: tuple(arrays),
            "list-fortran": lambda: [np.asfortranarray(a) for a in arrays],
            "list-readonly": lambda: [_readonly(a) for a in arrays],
            "list-frames": lambda: [pd.DataFrame(a) for a in arrays],
            "list-nested": lambda: [a.tolist() for a in arrays],
            "list-memmap": lambda: [_memmap(a, folder) for a in arrays],
            "list-reversed": lambda: [_reversed(a, 0) for a in arrays],
        }[c]()
    flat = np.concatenate([a.ravel() for a in arrays]) if arrays else np.zeros(0)
    return {
        "1d": lambda: flat,
        "4d": lambda: flat.reshape(1, 1, -1, 1),
        "scalar": lambda: 3.0,
        "none": lambda: None,
        "string": lambda: "not an array",
        "dict": lambda: {"X": flat},
        "empty-list": lambda: [],
        "list-of-1d-and-2d": lambda: [np.zeros((2, 2)), np.zeros(2)],
    }[c]()


@dataclass
class Facts:
    """What a recipe's input is, so the expected outcome can be derived."""

    structure_ok: bool  # 2D, 3D or list, at least one sequence and feature
    convertible: bool  # numeric (no strings, no complex)
    finite: bool
    moderate: bool
    n_sequences: int
    lengths: np.ndarray
    n_features: int
    family: str

    def clean(self, min_length=1):
        return (
            self.structure_ok
            and self.convertible
            and self.finite
            and int(self.lengths.min()) >= min_length
        )


def facts(recipe, real):
    ok = recipe.family != "bad" and recipe.n_sequences >= 1 and recipe.n_features >= 1
    family = recipe.family
    if recipe.container in ("list-nested", "3d-nested"):
        # A list of nested lists is a list of sequences, and comes back as one;
        # it cannot tell an empty sequence's width.
        family = "list"
        ok = ok and int(recipe.lengths.min()) >= 1
    convertible = real is not None
    finite = convertible and all(np.isfinite(a).all() for a in real)
    return Facts(
        structure_ok=ok,
        convertible=convertible,
        finite=finite,
        moderate=recipe.scale in MODERATE,
        n_sequences=recipe.n_sequences,
        lengths=recipe.lengths if recipe.n_sequences else np.zeros(1, dtype=int),
        n_features=recipe.n_features,
        family=family,
    )


# ------------------------------------------------------------------ checking


def _call(fn, *args, **kwargs):
    """Run ``fn``; return ("ok", result) or ("raised", exception).

    Anything but ValueError or TypeError is a failure of the property.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return "ok", fn(*args, **kwargs)
        except (ValueError, TypeError) as exc:
            assert str(exc).strip(), f"{type(exc).__name__} without a message"
            return "raised", exc


def _expected_shapes(f, n_out, per_step):
    """Shape(s) of a per-step or one-per-sequence result for input facts ``f``."""
    if not per_step:
        return (f.n_sequences,) if n_out is None else (f.n_sequences, n_out)
    if f.family == "2d":
        return (f.n_sequences, n_out)
    if f.family == "3d":
        return (f.n_sequences, int(f.lengths[0]), n_out)
    return [(int(n), n_out) for n in f.lengths]


def assert_finite_shaped(result, shapes, dtype=np.float64):
    if isinstance(shapes, list):
        assert isinstance(result, list), type(result)
        assert [r.shape for r in result] == shapes
        parts = result
    else:
        assert isinstance(result, np.ndarray), type(result)
        assert result.shape == shapes, (result.shape, shapes)
        parts = [result]
    for p in parts:
        assert p.dtype == dtype, p.dtype
        assert np.isfinite(p).all(), "non-finite values in the result"


def assert_named(exc, f, n_expected):
    """When one thing is wrong with clean-looking input, the message names it."""
    message = str(exc).lower()
    others_fine = f.structure_ok and f.convertible and int(f.lengths.min()) >= 2
    if others_fine and not f.finite and f.n_features == n_expected:
        assert "nan" in message or "inf" in message, message
    if f.structure_ok and f.convertible and f.finite and f.n_features != n_expected:
        assert "feature" in message, message


class Tally:
    """Counts the examples of one property and their outcomes."""

    def __init__(self, name):
        self.name = name
        self.counts = Counter()

    def add(self, outcome):
        self.counts[outcome] += 1

    def report(self, min_each):
        total = sum(self.counts.values())
        print(
            f"\n[hypothesis] {self.name}: {total} examples "
            f"({self.counts['ok']} returned, {self.counts['raised']} raised)"
        )
        assert self.counts["ok"] >= min_each, self.counts
        assert self.counts["raised"] >= min_each, self.counts


@pytest.fixture(scope="module")
def folder():
    path = tempfile.mkdtemp(prefix="skgru-hypothesis-")
    yield path
    shutil.rmtree(path, ignore_errors=True)


# ------------------------------------------------------------ fitted models


@pytest.fixture(scope="module")
def fitted():
    """Tiny fitted models: each cell x {next-step, one target, per-step targets}."""
    rng = np.random.RandomState(0)
    X = rng.normal(size=(4, 6, N_FEATURES))
    targets = {"next": None, "last": X[:, -1, 0] * 2.0, "step": X[..., :1] * 3.0}
    models = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for cell, make in CELLS.items():
            for kind, y in targets.items():
                models[cell, kind] = make(**TINY).fit(X, y)
    return models


MODEL_KEYS = [(c, k) for c in CELLS for k in ("next", "last", "step")]
N_OUT = {"next": N_FEATURES, "last": None, "step": 1}


# --------------------------------------------------------------------- fit


@st.composite
@np.errstate(over="ignore")
def targets_for(draw, recipe, prefer=()):
    """A y for fit or score: None, matching X in any target kind, or broken.

    ``prefer`` lists kinds drawn more often (those a fitted model can score).
    Returns the kind, y, and whether y's magnitude is moderate.
    """
    kind = draw(
        st.sampled_from(
            list(prefer) * 4
            + [
                "none",
                "none",
                "last-1d",
                "last-2d",
                "step-3d",
                "step-list",
                "wrong-length",
                "nan",
                "strings",
            ]
        )
    )
    n = recipe.n_sequences
    rng = np.random.RandomState(draw(st.integers(0, 2**16)))
    # Huge targets overflow to inf here on purpose: y then holds inf.
    scale = rng.choice(MODERATE + (1.0,) * 3 + HUGE)
    moderate = scale in MODERATE
    lengths = recipe.lengths
    if kind == "none":
        return kind, None, True
    if kind == "last-1d":
        return kind, scale * rng.normal(size=n), moderate
    if kind == "last-2d":
        return kind, scale * rng.normal(size=(n, draw(st.integers(1, 2)))), moderate
    if kind == "step-3d":
        T = int(lengths.max()) if n else 0
        return kind, scale * rng.normal(size=(n, T, 1)), moderate
    if kind == "step-list":
        return kind, [scale * rng.normal(size=(int(m), 1)) for m in lengths], moderate
    if kind == "wrong-length":
        return kind, rng.normal(size=n + 1), moderate
    if kind == "nan":
        y = rng.normal(size=n)
        if n:
            y[0] = np.nan
        return kind, y, moderate
    return kind, np.array(["a"] * n, dtype=object), moderate


def _finite_numbers(y):
    """Whether ``y`` (None, an array or a list of arrays) holds only finite numbers."""
    if y is None:
        return True
    parts = y if isinstance(y, list) else [y]
    return all(p.dtype.kind == "f" and np.isfinite(p).all() for p in parts)


def _fit_must_work(f, y_kind, y_moderate):
    if not (f.moderate and f.clean() and y_moderate):
        return False
    if y_kind == "none":
        return f.family != "2d" and int(f.lengths.min()) >= 2
    if y_kind in ("last-1d", "last-2d"):
        return True
    if y_kind == "step-3d":
        return f.family == "3d"
    if y_kind == "step-list":
        return f.family != "2d"
    return False


@pytest.mark.parametrize("max_examples", [400])
def test_fit_returns_a_usable_model_or_a_clear_error(fitted, folder, max_examples):
    tally = Tally("fit")

    clean = np.random.RandomState(1).normal(size=(2, 5, N_FEATURES))

    @settings(max_examples=max_examples, **SETTINGS)
    @given(
        data=st.data(),
        cell=st.sampled_from(sorted(CELLS)),
        dtype=st.sampled_from(["float32", "float64"]),
        refit=st.booleans(),
    )
    def prop(data, cell, dtype, refit):
        recipe = data.draw(recipes())
        y_kind, y, y_moderate = data.draw(targets_for(recipe))
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"{recipe}\n{f}\ny={y_kind} refit={refit}")
        before = None if not isinstance(X, np.ndarray) else np.array(X, copy=True)
        if refit:
            model = copy.deepcopy(fitted[cell, "next"]).set_params(dtype=dtype)
            previous = model.predict(clean)
        else:
            model = CELLS[cell](**TINY, dtype=dtype)
        outcome, result = _call(model.fit, X, y)
        tally.add(outcome)
        if outcome == "raised":
            assert not _fit_must_work(f, y_kind, y_moderate), f"clean input refused: {result!r}"
            assert_named(result, f, f.n_features)
            # A failed fit leaves the estimator as it was: unfitted, or the old model.
            if refit:
                assert model.n_features_in_ == N_FEATURES
                np.testing.assert_array_equal(model.predict(clean), previous)
            else:
                with pytest.raises(NotFittedError):
                    model.predict(clean)
            return
        assert result is model
        assert f.finite and f.structure_ok, "non-finite or malformed X was accepted"
        assert _finite_numbers(y) and y_kind not in ("wrong-length", "strings"), (
            "a bad y was accepted"
        )
        assert model.n_features_in_ == f.n_features
        if before is not None:
            np.testing.assert_array_equal(np.asarray(X), before)  # X is not changed
        # What fit accepted, predict must handle.
        per_step = y_kind in ("none", "step-3d", "step-list")
        n_out = {
            "none": f.n_features,
            "last-1d": None,
            "step-3d": 1,
            "step-list": 1,
            "last-2d": y.shape[1] if y_kind == "last-2d" else None,
        }[y_kind]
        pred = _call(model.predict, X)
        assert pred[0] == "ok", pred[1]
        assert_finite_shaped(pred[1], _expected_shapes(f, n_out, per_step))

    prop()
    tally.report(min_each=max_examples // 20)


# ----------------------------------------------------------------- predict


@pytest.mark.parametrize("max_examples", [400])
def test_predict_returns_finite_shaped_output_or_a_clear_error(fitted, folder, max_examples):
    tally = Tally("predict")

    @settings(max_examples=max_examples, **SETTINGS)
    @given(data=st.data(), key=st.sampled_from(MODEL_KEYS))
    def prop(data, key):
        model = fitted[key]
        recipe = data.draw(recipes(n_features=N_FEATURES))
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"{recipe}\n{f}")
        outcome, result = _call(model.predict, X)
        tally.add(outcome)
        if outcome == "raised":
            assert not (f.moderate and f.clean() and f.n_features == N_FEATURES), result
            assert_named(result, f, N_FEATURES)
            return
        assert f.clean() and f.n_features == N_FEATURES, "bad X was accepted"
        per_step = key[1] != "last"
        assert_finite_shaped(result, _expected_shapes(f, N_OUT[key[1]], per_step))

    prop()
    tally.report(min_each=max_examples // 20)


# ------------------------------------------------------------------- score


@pytest.mark.parametrize("max_examples", [300])
def test_score_returns_a_finite_float_or_a_clear_error(fitted, folder, max_examples):
    tally = Tally("score")

    @settings(max_examples=max_examples, **SETTINGS)
    @given(data=st.data(), key=st.sampled_from(MODEL_KEYS))
    def prop(data, key):
        model = fitted[key]
        recipe = data.draw(recipes(n_features=N_FEATURES, families=("3d", "list", "2d")))
        prefer = {"next": ["none"], "last": ["last-1d"], "step": ["step-3d", "step-list"]}
        y_kind, y, y_moderate = data.draw(targets_for(recipe, prefer[key[1]]))
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"{recipe}\n{f}\ny={y_kind}")
        outcome, result = _call(model.score, X, y)
        tally.add(outcome)
        if outcome == "raised":
            if f.moderate and y_moderate and f.clean(min_length=2) and f.n_features == N_FEATURES:
                # Clean X and a y that fits the model must be scored.
                rows = int(f.lengths.sum())
                fits = {
                    "next": y_kind == "none" and f.family != "2d" and rows - f.n_sequences >= 2,
                    "last": y_kind == "last-1d" and f.n_sequences >= 2,
                    # A 3D y fits X whose sequences all have one length.
                    "step": rows >= 2
                    and (
                        y_kind == "step-list"
                        or (y_kind == "step-3d" and len(set(f.lengths.tolist())) == 1)
                    ),
                }[key[1]]
                assert not fits, f"clean input refused: {result!r}"
            assert_named(result, f, N_FEATURES)
            return
        assert f.clean() and f.n_features == N_FEATURES, "bad X was accepted"
        assert _finite_numbers(y) and y_kind not in ("wrong-length", "strings"), (
            "a bad y was accepted"
        )
        assert type(result) is float and np.isfinite(result), result

    prop()
    tally.report(min_each=max_examples // 20)


# ------------------------------------------------------------------ sample


@pytest.mark.parametrize("max_examples", [300])
def test_sample_returns_finite_frames_or_a_clear_error(fitted, folder, max_examples):
    tally = Tally("sample")
    steps = st.one_of(
        st.integers(1, 4),
        st.integers(1, 4),
        st.sampled_from([0, -1, 2.0, True, "3", None, np.int64(2)]),
    )
    noise = st.sampled_from([0.0, 0.5, 1, 0.0, 0.5, -1.0, np.nan, np.inf, "a", None])
    # Only next-step models can sample; the others must refuse.
    keys = st.sampled_from([k for k in MODEL_KEYS if k[1] == "next"] * 3 + MODEL_KEYS)

    @settings(max_examples=max_examples, **SETTINGS)
    @given(data=st.data(), key=keys, n_steps=steps, noise_scale=noise)
    def prop(data, key, n_steps, noise_scale):
        # A quarter of the examples are valid calls. Left to chance, valid
        # ones are rare, and how rare depends on which modules are loaded:
        # hypothesis favours the literal constants of the local modules it
        # finds in sys.modules, so the same seed draws other examples after
        # another test has imported more of them.
        if random.Random(data.draw(st.integers(0, 2**32 - 1))).random() < 0.25:
            key = (key[0], "next")
            n_steps = data.draw(st.integers(1, 4))
            noise_scale = data.draw(st.sampled_from([0.0, 0.5, 1.0]))
            recipe = data.draw(recipes(n_features=N_FEATURES, clean=True))
        else:
            recipe = data.draw(recipes(n_features=N_FEATURES))
        model = fitted[key]
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"{recipe}\n{f}")
        outcome, result = _call(model.sample, X, n_steps, noise_scale=noise_scale, random_state=0)
        tally.add(outcome)
        good_steps = (
            isinstance(n_steps, (int, np.integer))
            and not isinstance(n_steps, bool)
            and n_steps >= 1
        )
        good_noise = (
            isinstance(noise_scale, (int, float)) and np.isfinite(noise_scale) and noise_scale >= 0
        )
        if outcome == "raised":
            assert not (
                f.moderate
                and f.clean()
                and f.n_features == N_FEATURES
                and key[1] == "next"
                and good_steps
                and good_noise
            ), result
            return
        assert good_steps and good_noise and key[1] == "next"
        assert f.clean() and f.n_features == N_FEATURES, "bad X was accepted"
        assert_finite_shaped(result, (f.n_sequences, int(n_steps), N_FEATURES))

    prop()
    tally.report(min_each=max_examples // 20)


# ------------------------------------------------------------- normalizer


@pytest.fixture(scope="module")
def normalizers():
    """Fitted normalizers: plain (4 channels, one constant) and root (7 channels)."""
    rng = np.random.RandomState(0)
    plain = rng.normal(size=(3, 8, 4))
    plain[..., 1] = 5.0
    root = rng.normal(size=(3, 8, 7))
    root[..., 3:5] = np.cumsum(root[..., 3:5], axis=1)
    return {
        "plain": MocapNormalizer().fit(plain),
        "keep": MocapNormalizer(drop_constant=False).fit(plain),
        "root": MocapNormalizer(root_transform=True).fit(root),
    }


def _stacked(result):
    """All frames of a 2D, 3D or list result as one (n_frames, n_features) array."""
    if isinstance(result, list):
        return np.concatenate(result)
    return result.reshape(-1, result.shape[-1])


def _float_out_dtype(recipe, X):
    """float32 in, float32 out; everything else comes out float64."""
    kinds = {"float32"}
    if recipe.dtype in kinds and recipe.container not in ("3d-nested", "2d-nested", "list-nested"):
        return np.float32
    return np.float64


@pytest.mark.parametrize("method", ["transform", "inverse_transform"])
@pytest.mark.parametrize("max_examples", [300])
def test_normalizer_maps_sequences_back_and_forth_or_raises_clearly(
    normalizers, folder, method, max_examples
):
    tally = Tally(f"MocapNormalizer.{method}")

    @settings(max_examples=max_examples, **SETTINGS)
    @given(data=st.data(), name=st.sampled_from(sorted(normalizers)))
    def prop(data, name):
        norm = normalizers[name]
        width_in = norm.n_features_in_ if method == "transform" else norm.n_features_out_
        width_out = norm.n_features_out_ if method == "transform" else norm.n_features_in_
        recipe = data.draw(recipes(n_features=width_in))
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"{name}\n{recipe}\n{f}")
        before = None if not isinstance(X, np.ndarray) else np.array(X, copy=True)
        outcome, result = _call(getattr(norm, method), X)
        tally.add(outcome)
        root = norm.root_transform
        needs = 2 if root and method == "transform" else 1
        if outcome == "raised":
            must = (
                f.moderate
                and f.clean(min_length=needs)
                and f.n_features == width_in
                and not (root and f.family == "2d")
            )
            assert not must, f"clean input refused: {result!r}"
            assert_named(result, f, width_in)
            return
        assert f.clean() and f.n_features == width_in, "bad X was accepted"
        if before is not None:
            np.testing.assert_array_equal(np.asarray(X), before)
        assert_finite_shaped(
            result, _expected_shapes(f, width_out, per_step=True), dtype=_float_out_dtype(recipe, X)
        )

    prop()
    tally.report(min_each=max_examples // 20)


@pytest.mark.parametrize("max_examples", [300])
def test_normalizer_fit_learns_finite_statistics_or_raises_clearly(folder, max_examples):
    tally = Tally("MocapNormalizer.fit")

    clean = np.random.RandomState(1).normal(size=(2, 5, 7))

    @settings(max_examples=max_examples, **SETTINGS)
    @given(data=st.data(), drop=st.booleans(), root=st.booleans(), refit=st.booleans())
    def prop(data, drop, root, refit):
        recipe = data.draw(recipes(n_features=7 if root else None))
        X, real = build(recipe, folder)
        f = facts(recipe, real)
        note(f"drop_constant={drop} root_transform={root} refit={refit}\n{recipe}\n{f}")
        norm = MocapNormalizer(drop_constant=drop, root_transform=root)
        if refit:
            previous = norm.fit(clean).transform(clean)
        outcome, result = _call(norm.fit, X)
        tally.add(outcome)
        if outcome == "raised":
            assert_named(result, f, f.n_features)
            if f.moderate and f.clean():
                # Clean input is refused only for the documented reasons.
                message = str(result)
                assert "constant" in message or "root_transform" in message, message
            # A failed fit leaves the normalizer as it was: unfitted, or the old one.
            if refit:
                np.testing.assert_array_equal(norm.transform(clean), previous)
            else:
                assert not [k for k in vars(norm) if k.endswith("_")], vars(norm)
                with pytest.raises(NotFittedError):
                    norm.transform(clean)
            return
        assert f.clean() and f.structure_ok, "bad X was accepted"
        assert norm.n_features_in_ == f.n_features
        for attr in ("mean_", "scale_", "constant_values_"):
            assert np.isfinite(getattr(norm, attr)).all(), attr
        assert (norm.scale_ > 0).all()
        # Whatever fit accepted, transform and inverse_transform must handle.
        out = _call(norm.transform, X)
        assert out[0] == "ok", out[1]
        back = _call(norm.inverse_transform, out[1])
        assert back[0] == "ok", back[1]
        if not root:
            # The round trip gives X back (constant channels to within constant_tol).
            frames = np.concatenate(real)
            tol = 1e-5 if out[1][0].dtype == np.float32 else 1e-9
            atol = tol * max(1.0, float(np.abs(frames).max()) if frames.size else 1.0)
            np.testing.assert_allclose(_stacked(back[1]), frames, rtol=tol, atol=atol)

    prop()
    tally.report(min_each=max_examples // 20)
