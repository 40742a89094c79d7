"""What the experiments hand to the report: shared result types, and their JSON.

Each experiment returns a dataclass; report.json is written from those
dataclasses by :func:`to_json`. A field whose metadata is
:data:`NOT_IN_REPORT` (arrays the figures need) stays out of the JSON, and
one marked :data:`OMIT_IF_NONE` is left out when it is None, so optional
entries keep the schema of the models that have them.
"""

import math
from dataclasses import dataclass, fields, is_dataclass

import numpy as np

#: Field metadata: the field is for the figures, not for report.json.
NOT_IN_REPORT = {"in_report": False}
#: Field metadata: the field is left out of report.json when it is None.
OMIT_IF_NONE = {"omit_if_none": True}


@dataclass(frozen=True)
class SeedSummary:
    """One number measured over several seeds: the values, their mean and std.

    A value is NaN where the seed's fit gave no number (its training
    diverged); the mean and std are over the others, and NaN if there are none.
    """

    values: tuple
    mean: float
    std: float

    @classmethod
    def of(cls, values):
        values = tuple(float(v) for v in values)
        finite = [v for v in values if math.isfinite(v)]
        if not finite:
            return cls(values=values, mean=float("nan"), std=float("nan"))
        return cls(values=values, mean=float(np.mean(finite)), std=float(np.std(finite)))


def _dataclass_to_json(value):
    out = {}
    for f in fields(value):
        item = getattr(value, f.name)
        if not f.metadata.get("in_report", True):
            continue
        if item is None and f.metadata.get("omit_if_none", False):
            continue
        out[f.name] = to_json(item)
    return out


def to_json(value):
    """A JSON-safe copy of a result.

    Dataclasses become dictionaries of their reported fields, dictionary keys
    become strings, numpy scalars and arrays become Python numbers and lists,
    and NaN and infinities become None (JSON has no such numbers).
    """
    if is_dataclass(value) and not isinstance(value, type):
        return _dataclass_to_json(value)
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value
