"""Writing a benchmark's results: ``NAME.json`` (everything) and ``NAME.md`` (the tables).

Shared by the speed comparisons (:mod:`benchmarks.speed`) and the studies
(:mod:`benchmarks.studies`).
"""

import json

import numpy as np


def jsonable(value):
    """``value`` with numpy scalars made Python numbers and every key a string."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def write_results(out, name, results, text):
    """Write ``name.json`` (``results``) and ``name.md`` (``text``) into the folder ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(results, indent=2, default=float))
    (out / f"{name}.md").write_text(text)


def publish(out, name, results, text):
    """The end of a benchmark command: :func:`write_results`, the table printed; exit status 0."""
    write_results(out, name, results, text)
    print(text)
    return 0
