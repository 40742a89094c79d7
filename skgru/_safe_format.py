"""Models as plain data: the payload of skgru's safe model files.

A model is written as a JSON document and the numeric arrays it refers to,
together in an ``.npz`` archive that is read back with
``numpy.load(..., allow_pickle=False)``. The document names each estimator's
class from a fixed allow-list (:data:`ESTIMATORS`), holds its parameters as
JSON and describes every other attribute by its type. Reading a file looks
classes up in that list and builds values from the types below: nothing a
file names is imported, and nothing it holds is executed.

The values a document holds:

* JSON's own: None, bool, int, str, float and list (NaN and the infinities,
  which JSON lacks, are tagged);
* tuples, and dicts with keys of any of these types;
* numpy scalars with their dtype; numpy arrays, numeric or of str;
* torch tensors (stored from the CPU) of the dtypes numpy shares;
* the fitted network, :class:`~skgru._nn.network.SequenceNetwork`, as its
  constructor's arguments and its weights;
* the allow-listed estimators, as their parameters and the rest of the state
  that pickling keeps (``__getstate__``). They are rebuilt with
  ``__setstate__``, so that a loaded model is what an unpickled one would be:
  on the CPU when the saved device is missing, with the same version warning.

Values of other types are refused when saving, naming where they are, rather
than dropped or approximated.
"""

import inspect
import io
import json
import math
import re
import struct
import zipfile

import numpy as np
import torch
from sklearn.pipeline import Pipeline

from ._nn.network import SequenceNetwork
from .ensemble import SeedEnsembleRegressor
from .preprocessing import MocapNormalizer
from .regressors import GRUSequenceRegressor, TanhSequenceRegressor

__all__ = ["ESTIMATORS", "InvalidModelData", "dump", "load"]

# Public names, not module paths: code can move between modules without
# making older files unreadable.
ESTIMATORS = {
    "skgru.GRUSequenceRegressor": GRUSequenceRegressor,
    "skgru.TanhSequenceRegressor": TanhSequenceRegressor,
    "skgru.MocapNormalizer": MocapNormalizer,
    "skgru.SeedEnsembleRegressor": SeedEnsembleRegressor,
    "sklearn.pipeline.Pipeline": Pipeline,
}
_NAMES = {cls: name for name, cls in ESTIMATORS.items()}

# The archive member holding the JSON document; arrays are a0, a1, ...
_DOCUMENT = "model"
_MEMBER = re.compile(r"(model|a(0|[1-9][0-9]*))\.npy")
_ZIP_MAGIC = b"PK\x03\x04"
# A zip member's local header before its name and extra field.
_LOCAL_HEADER_BYTES = 30

_NETWORK_DTYPES = {"float32": torch.float32, "float64": torch.float64}
_SCALAR_DTYPES = {
    np.dtype(name).str: np.dtype(name)
    for name in (
        "bool",
        "int8",
        "int16",
        "int32",
        "int64",
        "uint8",
        "uint16",
        "uint32",
        "uint64",
        "float16",
        "float32",
        "float64",
    )
}
_ARRAY_KINDS = "biufcU"
_TENSOR_KINDS = "biufc"
_NON_FINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_PRIMITIVES = (type(None), bool, int, float, str)

_ADVICE = (
    "The safe format stores data only; save such a model with "
    "format='pickle' or joblib.dump instead, and load those files only from "
    "sources you trust."
)


class InvalidModelData(ValueError):
    """The payload is not a model document that skgru can read."""


def _type_name(value):
    kind = type(value)
    return (
        kind.__qualname__
        if kind.__module__ == "builtins"
        else (f"{kind.__module__}.{kind.__qualname__}")
    )


def _refuse(where, problem):
    raise TypeError(f"Cannot save {where} in the safe format: {problem}. {_ADVICE}")


def _item_where(where, index, item):
    # Pipeline steps read better by name than by position.
    if type(item) is tuple and len(item) == 2 and type(item[0]) is str:
        return f"{where}[{item[0]!r}]"
    return f"{where}[{index}]"


class _Encoder:
    """Turns a model into a JSON document, collecting its arrays."""

    def __init__(self):
        self.arrays = {}

    def _store(self, array):
        key = f"a{len(self.arrays)}"
        self.arrays[key] = array
        return key

    def encode(self, value, where, parameter=False):
        kind = type(value)
        if kind in _PRIMITIVES:
            if kind is float and not math.isfinite(value):
                return {"type": "float", "value": repr(value)}
            return value
        if kind is list or kind is tuple:
            items = [
                self.encode(item, _item_where(where, i, item), parameter)
                for i, item in enumerate(value)
            ]
            return items if kind is list else {"type": "tuple", "items": items}
        if kind is dict:
            return {
                "type": "dict",
                "items": [
                    [
                        self.encode(k, f"{where} (a key)", parameter),
                        self.encode(v, f"{where}[{k!r}]", parameter),
                    ]
                    for k, v in value.items()
                ],
            }
        if isinstance(value, np.generic):
            return self._scalar(value, where)
        if kind in _NAMES:
            return self._estimator(value, where)
        if parameter:
            _refuse(where, f"it is a parameter of type {_type_name(value)}, which JSON cannot hold")
        if kind is np.ndarray:
            return self._array(value, where)
        if isinstance(value, torch.Tensor):
            return self._tensor(value, where)
        if kind is SequenceNetwork:
            return self._network(value, where)
        if hasattr(value, "get_params"):
            _refuse(
                where,
                f"{_type_name(value)} is not one of the estimators it "
                f"stores ({', '.join(ESTIMATORS)})",
            )
        _refuse(where, f"it is a {_type_name(value)}, a type the format does not hold")

    def _scalar(self, value, where):
        if value.dtype.str not in _SCALAR_DTYPES:
            _refuse(where, f"it is a numpy scalar of dtype {value.dtype}")
        return {
            "type": "numpy_scalar",
            "dtype": value.dtype.str,
            "value": self.encode(value.item(), where),
        }

    def _array(self, value, where):
        if value.dtype.kind == "O":
            items = value.ravel(order="C").tolist()
            if not all(type(item) is str for item in items):
                _refuse(where, "it is an object array holding values other than str")
            return {"type": "str_array", "shape": list(value.shape), "items": items}
        if value.dtype.kind not in _ARRAY_KINDS or value.dtype.fields is not None:
            _refuse(where, f"it is an array of dtype {value.dtype}")
        return {"type": "ndarray", "key": self._store(value)}

    def _tensor(self, value, where):
        tensor = value.detach().cpu().resolve_conj().resolve_neg()
        if tensor.layout != torch.strided:
            _refuse(where, f"it is a tensor of layout {tensor.layout}")
        try:
            array = tensor.numpy()
        except (TypeError, RuntimeError):
            _refuse(where, f"it is a tensor of dtype {tensor.dtype}, which numpy lacks")
        return {
            "type": "tensor",
            "key": self._store(array),
            "requires_grad": bool(value.requires_grad),
        }

    def _network(self, value, where):
        state = value.state_dict()
        dtypes = {
            str(t.dtype).removeprefix("torch.") for t in state.values() if t.is_floating_point()
        }
        if len(dtypes) != 1 or not dtypes <= set(_NETWORK_DTYPES):
            _refuse(
                where,
                f"its weights are of dtypes {sorted(dtypes)}, not all "
                f"of one of {sorted(_NETWORK_DTYPES)}",
            )
        return {
            "type": "network",
            "config": {
                key: self.encode(item, f"{where}.config[{key!r}]", parameter=True)
                for key, item in value.config.items()
            },
            "dtype": dtypes.pop(),
            "training": bool(value.training),
            "state": {name: self._tensor(t, f"{where}.{name}") for name, t in state.items()},
        }

    def _estimator(self, value, where):
        if type(value) is Pipeline and value.memory is not None:
            _refuse(where, "its memory caches pickles in a folder; set memory=None to save it")
        state = value.__getstate__()
        if type(state) is not dict:
            _refuse(where, f"its pickled state is a {_type_name(state)}, not a dict")
        names = set(type(value)._get_param_names())
        params, attributes = {}, {}
        for key, item in state.items():
            if type(key) is not str:
                _refuse(where, f"it has an attribute named {key!r}, not a str")
            if key in names:
                params[key] = self.encode(item, f"{where}.{key}", parameter=True)
            else:
                attributes[key] = self.encode(item, f"{where}.{key}")
        return {
            "type": "estimator",
            "class": _NAMES[type(value)],
            "params": params,
            "attributes": attributes,
        }


def dump(model):
    """The safe payload of ``model``, as bytes, and the name of its class.

    Raises TypeError, naming the attribute, for anything the format cannot hold.
    """
    if type(model) not in _NAMES:
        _refuse(
            f"a {_type_name(model)}",
            f"the format stores only {', '.join(ESTIMATORS)} (Pipelines of the others)",
        )
    encoder = _Encoder()
    document = {"root": encoder.encode(model, type(model).__name__)}
    text = json.dumps(document, allow_nan=False, separators=(",", ":"))
    members = {_DOCUMENT: np.frombuffer(text.encode("utf-8"), dtype=np.uint8)}
    buffer = io.BytesIO()
    np.savez(buffer, **members, **encoder.arrays)
    return buffer.getvalue(), _NAMES[type(model)]


# ------------------------------------------------------------------ reading


def _expect(condition, where, problem):
    if not condition:
        raise InvalidModelData(f"{where} {problem}")


def _str_keys(mapping, where):
    _expect(
        type(mapping) is dict and all(type(k) is str for k in mapping),
        where,
        "is not a JSON object",
    )


_FIELDS = {
    "float": {"value"},
    "tuple": {"items"},
    "dict": {"items"},
    "numpy_scalar": {"dtype", "value"},
    "ndarray": {"key"},
    "str_array": {"shape", "items"},
    "tensor": {"key", "requires_grad"},
    "network": {"config", "dtype", "training", "state"},
    "estimator": {"class", "params", "attributes"},
}


class _Decoder:
    """Builds values back from a document and the archive's arrays."""

    def __init__(self, archive):
        self.archive = archive
        self.used = set()

    def decode(self, node, where):
        if type(node) in _PRIMITIVES:
            return node
        if type(node) is list:
            return [self.decode(item, f"{where}[{i}]") for i, item in enumerate(node)]
        kind = node.get("type") if type(node) is dict else None
        _expect(kind in _FIELDS, where, f"is of an unknown kind ({kind!r})")
        _expect(
            set(node) == _FIELDS[kind] | {"type"},
            where,
            f"has the fields {sorted(node)}, not those of a {kind}",
        )
        return getattr(self, f"_read_{kind}")(node, where)

    def array(self, key, where, kinds):
        _expect(
            type(key) is str
            and f"{key}.npy" in self.archive.names
            and key != _DOCUMENT
            and key not in self.used,
            where,
            f"refers to an array {key!r} that the archive does not hold",
        )
        self.used.add(key)
        try:
            array = self.archive.npz[key]
        except Exception as exc:
            raise InvalidModelData(f"the array of {where} cannot be read: {exc}") from None
        _expect(
            array.dtype.kind in kinds and array.dtype.fields is None,
            where,
            f"has an array of dtype {array.dtype}",
        )
        return array

    def _read_float(self, node, where):
        _expect(node["value"] in _NON_FINITE, where, "is not a number")
        return _NON_FINITE[node["value"]]

    def _read_tuple(self, node, where):
        _expect(type(node["items"]) is list, where, "has no list of items")
        return tuple(self.decode(node["items"], where))

    def _read_dict(self, node, where):
        items = node["items"]
        _expect(
            type(items) is list and all(type(p) is list and len(p) == 2 for p in items),
            where,
            "does not hold key-value pairs",
        )
        result = {}
        for key, value in items:
            key = self.decode(key, f"{where} (a key)")
            _expect(_hashable(key), where, f"has a key of type {_type_name(key)}")
            result[key] = self.decode(value, f"{where}[{key!r}]")
        return result

    def _read_numpy_scalar(self, node, where):
        dtype = _SCALAR_DTYPES.get(node["dtype"]) if type(node["dtype"]) is str else None
        _expect(dtype is not None, where, f"has an unknown scalar dtype {node['dtype']!r}")
        value = self.decode(node["value"], where)
        wanted = {"b": (bool,), "i": (int,), "u": (int,), "f": (float,)}[dtype.kind]
        _expect(type(value) in wanted, where, f"holds a {_type_name(value)}, not a {dtype}")
        try:
            return dtype.type(value)
        except OverflowError:
            raise InvalidModelData(f"{where} does not fit in {dtype}") from None

    def _read_ndarray(self, node, where):
        return self.array(node["key"], where, _ARRAY_KINDS)

    def _read_str_array(self, node, where):
        shape, items = node["shape"], node["items"]
        _expect(
            type(shape) is list
            and all(type(n) is int and n >= 0 for n in shape)
            and type(items) is list
            and all(type(s) is str for s in items)
            and math.prod(shape) == len(items),
            where,
            "is not an array of str",
        )
        array = np.empty(len(items), dtype=object)
        array[:] = items
        return array.reshape(shape)

    def _read_tensor(self, node, where):
        _expect(type(node["requires_grad"]) is bool, where, "has no requires_grad flag")
        array = self.array(node["key"], where, _TENSOR_KINDS)
        tensor = torch.from_numpy(np.array(array, copy=True, order="C"))
        return tensor.requires_grad_() if node["requires_grad"] else tensor

    def _read_network(self, node, where):
        config, state = node["config"], node["state"]
        _str_keys(config, f"{where}.config")
        _expect(
            all(type(v) in _PRIMITIVES for v in config.values()),
            f"{where}.config",
            "holds values other than numbers, str, bool and None",
        )
        accepted = set(inspect.signature(SequenceNetwork).parameters)
        _expect(
            set(config) <= accepted,
            f"{where}.config",
            f"has arguments {sorted(set(config) - accepted)} the network lacks",
        )
        dtype = _NETWORK_DTYPES.get(node["dtype"]) if type(node["dtype"]) is str else None
        _expect(dtype is not None, where, f"has an unknown dtype {node['dtype']!r}")
        _expect(type(node["training"]) is bool, where, "has no training flag")
        _str_keys(state, f"{where}.state")
        tensors = {}
        for name, sub in state.items():
            _expect(
                type(sub) is dict and sub.get("type") == "tensor",
                f"{where}.{name}",
                "is not a tensor",
            )
            tensors[name] = self.decode(sub, f"{where}.{name}")
            _expect(
                tensors[name].dtype == dtype,
                f"{where}.{name}",
                f"is {tensors[name].dtype}, not {dtype}",
            )
        # Every layer has weights of its own, so a file claims no more layers
        # than it holds tensors: building the layers below costs time and
        # memory per layer even with no storage.
        layers = config.get("num_layers", 1)
        _expect(
            type(layers) is int and 1 <= layers <= len(tensors),
            f"{where}.config",
            f"has num_layers={layers!r} for {len(tensors)} weight tensors",
        )
        # Built first with no storage: sizes a damaged file claims cannot
        # claim memory, and every weight is checked against them.
        with torch.random.fork_rng(devices=[]), torch.device("meta"):
            shapes = {k: tuple(v.shape) for k, v in SequenceNetwork(**config).state_dict().items()}
        found = {k: tuple(v.shape) for k, v in tensors.items()}
        if found != shapes:
            wrong = sorted(set(found) ^ set(shapes)) or sorted(
                k for k in found if found[k] != shapes[k]
            )
            raise InvalidModelData(
                f"{where} has weights that do not fit its configuration "
                f"(first of {len(wrong)}: {wrong[0]!r}, {found.get(wrong[0])} where the "
                f"configuration needs {shapes.get(wrong[0])})"
            )
        # Layers draw initial weights from the global generator, which a load
        # must leave as it was; the weights are replaced at once anyway.
        with torch.random.fork_rng(devices=[]), torch.device("cpu"):
            network = SequenceNetwork(**config).to(dtype=dtype)
        network.load_state_dict(tensors)
        return network.train(node["training"])

    def _read_estimator(self, node, where):
        name = node["class"]
        cls = ESTIMATORS.get(name) if type(name) is str else None
        _expect(
            cls is not None,
            where,
            f"names the class {name!r}, which is not one "
            f"of those skgru loads ({', '.join(ESTIMATORS)})",
        )
        params, attributes = node["params"], node["attributes"]
        _str_keys(params, f"{where}'s parameters")
        _str_keys(attributes, f"{where}'s attributes")
        signature = inspect.signature(cls.__init__).parameters
        names = set(cls._get_param_names())
        _expect(
            set(params) <= names,
            where,
            f"has parameters {sorted(set(params) - names)} that {name} lacks",
        )
        state = {}
        added = getattr(cls, "_parameters_added", {})
        for key in sorted(names - set(params)):
            # A parameter added after the file was written takes the value
            # that trains as before it existed, or else its default.
            default = added.get(key, signature[key].default)
            _expect(default is not inspect.Parameter.empty, where, f"lacks parameter {key!r}")
            state[key] = default
        for key, sub in params.items():
            state[key] = self.decode(sub, f"{where}.{key}")
        for key, sub in attributes.items():
            _check_attribute(cls, key, where)
            state[key] = self.decode(sub, f"{where}.{key}")
        _expect(
            cls is not Pipeline or state.get("memory") is None,
            where,
            "sets a Pipeline's memory, a folder to cache pickles in, which a safe "
            "file may not name",
        )
        model = cls.__new__(cls)
        model.__setstate__(state)
        try:
            # What fit checks, checked before the parameters are used (a
            # thread count, say) by predict.
            model._validate_params()
        except (TypeError, ValueError) as exc:
            raise InvalidModelData(f"{where} has an invalid parameter: {exc}") from None
        if cls is Pipeline:
            _check_pipeline_steps(model.steps, where)
        check = getattr(model, "_check_fitted_state", None)
        if check is not None:
            try:
                check()
            except ValueError as exc:
                raise InvalidModelData(f"{where}: {exc}") from None
        return model


def _check_pipeline_steps(steps, where):
    """Refuse a Pipeline whose steps are not named estimators the format loads.

    Pipeline checks its steps only when it is fitted or used, where a
    damaged file would fail with an error about some attribute.
    """
    loaded = tuple(ESTIMATORS.values())
    named = isinstance(steps, list) and all(
        isinstance(step, tuple) and len(step) == 2 and isinstance(step[0], str) for step in steps
    )
    _expect(named and steps, where, "has steps that are not (name, estimator) pairs")
    _expect(
        all(isinstance(e, loaded) or e in ("passthrough", None) for _, e in steps),
        where,
        "has a step that is not an estimator",
    )
    _expect(isinstance(steps[-1][1], loaded), where, "ends in a step that is not an estimator")


def _hashable(key):
    try:
        hash(key)
    except TypeError:
        return False
    return True


_ABSENT = object()


def _check_attribute(cls, key, where):
    """Refuse names that would hide anything the class defines.

    Methods and properties, and plain class attributes too: an instance's
    ``_parameter_constraints`` would replace the rules its parameters are
    checked by.
    """
    static = inspect.getattr_static(cls, key, _ABSENT)
    _expect(
        key.isidentifier() and not key.startswith("__") and static is _ABSENT,
        where,
        f"has an attribute {key!r} that would replace a part of {cls.__name__}",
    )


class _Archive:
    """The members of a payload's .npz archive, checked before any is read."""

    def __init__(self, payload):
        _expect(payload.startswith(_ZIP_MAGIC), "its model data", "is not an .npz archive")
        try:
            with zipfile.ZipFile(io.BytesIO(payload)) as archive:
                members = archive.infolist()
        except Exception as exc:
            raise InvalidModelData(f"its .npz archive cannot be read: {exc}") from None
        self.names = {m.filename for m in members}
        _expect(len(self.names) == len(members), "its .npz archive", "repeats a member")
        for member in members:
            _expect(
                _MEMBER.fullmatch(member.filename) is not None,
                "its .npz archive",
                f"holds an unexpected member {member.filename!r}",
            )
            _expect(
                member.compress_type == zipfile.ZIP_STORED,
                "its .npz archive",
                f"holds a compressed member {member.filename!r}",
            )
        _expect(f"{_DOCUMENT}.npy" in self.names, "its .npz archive", "has no model document")
        _expect(_disjoint(members, payload), "its .npz archive", "has members that overlap")
        try:
            self.npz = np.load(io.BytesIO(payload), allow_pickle=False)
        except Exception as exc:
            raise InvalidModelData(f"its .npz archive cannot be read: {exc}") from None

    def document(self):
        try:
            raw = self.npz[_DOCUMENT]
            _expect(raw.dtype == np.uint8 and raw.ndim == 1, "its model document", "is not text")
            return json.loads(
                raw.tobytes().decode("utf-8"),
                parse_constant=_refuse_constant,
                object_pairs_hook=unique_keys,
            )
        except InvalidModelData:
            raise
        except Exception as exc:
            raise InvalidModelData(f"its model document cannot be read: {exc}") from None


def _disjoint(members, payload):
    """Whether no two members share a byte: each ends before the next begins.

    Members that overlap would let a small file unpack into many times its
    size (some versions of ``zipfile`` do not look).
    """
    end = 0
    for member in sorted(members, key=lambda m: m.header_offset):
        start = member.header_offset
        local = payload[start : start + _LOCAL_HEADER_BYTES]
        if start < end or len(local) < _LOCAL_HEADER_BYTES:
            return False
        name_length, extra_length = struct.unpack("<HH", local[26:30])
        end = start + _LOCAL_HEADER_BYTES + name_length + extra_length + member.compress_size
    return end <= len(payload)


def _refuse_constant(name):
    raise ValueError(f"{name} is not JSON")


def unique_keys(pairs):
    """A JSON object's pairs as a dict; ValueError if a key repeats (``object_pairs_hook``)."""
    result = dict(pairs)
    if len(result) != len(pairs):
        raise ValueError("a JSON object repeats a key")
    return result


def load(payload, expected_class):
    """Rebuild the model of a payload written by :func:`dump`.

    ``expected_class`` is the class name the file's header announces. Raises
    InvalidModelData when the payload is not such a document; errors raised
    by an allow-listed class while it takes its state back propagate.
    """
    archive = _Archive(payload)
    with archive.npz:
        document = archive.document()
        _expect(
            type(document) is dict and set(document) == {"root"},
            "its model document",
            "does not describe one model",
        )
        root = document["root"]
        found = root.get("class") if type(root) is dict else None
        _expect(
            found == expected_class,
            "its model data",
            f"holds a {found!r} where its header announces a {expected_class!r}",
        )
        decoder = _Decoder(archive)
        model = decoder.decode(root, "the model")
        unused = sorted(archive.names - {f"{k}.npy" for k in decoder.used | {_DOCUMENT}})
        _expect(not unused, "its .npz archive", f"holds arrays nothing refers to: {unused}")
    return model
