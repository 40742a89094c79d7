"""How benchmark results are keyed, and the rows and targets built from them.

Every timed callable is identified by a :class:`Case`, a tuple of what it
runs. A benchmark times its cases into a dict keyed by those tuples, and its
summary looks the cases up by building the same tuples again: nothing is ever
read back out of a label.
"""

from dataclasses import dataclass, field
from typing import NamedTuple


class Case(NamedTuple):
    """What one timed callable runs.

    Attributes
    ----------
    workload : str
        The data and sizes, e.g. ``"W1"`` or ``"W3 batch 64"``.
    tool : str
        Who trains or generates: ``"skgru"``, ``"torch loop"`` or ``"skorch"``.
    cell : str
        The recurrent cell, ``"gru"`` or ``"tanh"``.
    setting : str, default=""
        What else differs from the plain case, e.g. ``"reset_after=False"``
        or ``"n_threads=2"``; empty for the plain case.
    """

    workload: str
    tool: str
    cell: str
    setting: str = ""

    @property
    def label(self):
        """Tool, cell and setting as the table shows them, e.g. ``"torch loop gru"``."""
        return " ".join(part for part in (self.tool, self.cell, self.setting) if part)


@dataclass(frozen=True)
class Measured:
    """What one benchmark measured.

    Attributes
    ----------
    times : dict of Case to dict
        The timings of :func:`benchmarks.speed._timing.interleaved`, by case.
    info : dict
        Everything else its summary needs (step counts, peak rates, sizes),
        ready for JSON.
    """

    times: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


def records(times):
    """The timings of ``times`` as JSON records, each carrying its case's fields."""
    return [{**case._asdict(), **entry} for case, entry in times.items()]


def ratio(times, case, baseline, key="wall_median"):
    """Median time of ``case`` over that of ``baseline``; ``key`` picks wall or CPU."""
    return times[case][key] / times[baseline][key]


class Summary:
    """The table's rows and the targets, filled in by each benchmark's summary."""

    def __init__(self):
        self.rows = []
        self.targets = []

    def row(
        self,
        section,
        measurement,
        value,
        baseline,
        baseline_value,
        ratio,
        cpu_ratio=None,
        unit="s",
        note="",
    ):
        """Add a row as given: a value, its baseline's value, and their ratios."""
        self.rows.append(
            {
                "section": section,
                "measurement": measurement,
                "value": value,
                "unit": unit,
                "baseline": baseline,
                "baseline_value": baseline_value,
                "ratio": ratio,
                "cpu_ratio": cpu_ratio,
                "note": note,
            }
        )

    def compare(
        self,
        section,
        measurement,
        times,
        case,
        baseline,
        *,
        baseline_name=None,
        cpu=True,
        scale=1.0,
        unit="s",
        note="",
    ):
        """Add the row of ``case`` against ``baseline``, both looked up in ``times``.

        ``scale`` turns median seconds into the unit shown (the ratios do not
        depend on it); ``baseline_name`` defaults to the baseline's label.
        """
        self.row(
            section,
            measurement,
            times[case]["wall_median"] * scale,
            baseline.label if baseline_name is None else baseline_name,
            times[baseline]["wall_median"] * scale,
            ratio(times, case, baseline),
            ratio(times, case, baseline, "cpu_median") if cpu else None,
            unit=unit,
            note=note,
        )

    def target(self, name, value, limit, better="lower"):
        """Add a target: ``value`` must be at most ``limit`` (or at least, ``better="higher"``)."""
        met = value <= limit if better == "lower" else value >= limit
        self.targets.append(
            {"target": name, "value": value, "limit": limit, "better": better, "met": bool(met)}
        )
