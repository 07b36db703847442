"""The benchmark registry: what a workload declares (its rows) and the list of workloads.

A workload is a module of ``tools/bench`` with a ``WORKLOAD = Workload(...)``; its ``rows``
function measures and returns :class:`Row` objects. ``make bench`` runs every workload in
:data:`WORKLOADS` and ``tools/bench/page.py`` renders their rows into docs/BENCHMARKS.md.
Adding a workload: write the module, add its name to :data:`WORKLOADS`.
"""

from __future__ import annotations

import importlib
import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass

#: every workload, in the order of the page (module names under tools/bench)
WORKLOADS = (
    "dry_friction",
    "hdc",
    "extension",
    "node",
    "flood",
    "multi",
    "bags",
    "start",
    "sweep",
    "kit",
)
#: a row id: lowercase words joined by dots, dashes or underscores (an anchor on the page)
ROW_ID = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")
_OPS = {">=": operator.ge, "<=": operator.le, "==": operator.eq}


@dataclass(frozen=True)
class Target:
    """A bound an issue sets on a row's value: ``value OP bound`` is met."""

    op: str
    bound: float | str
    issue: int

    def __post_init__(self) -> None:
        if self.op not in _OPS:
            raise ValueError(f"target operator {self.op!r} is not one of {', '.join(_OPS)}")

    def met(self, value: float | int | str) -> bool | None:
        """Whether ``value`` meets the target (None: no number to compare)."""
        if isinstance(self.bound, str) or isinstance(value, str):
            return value == self.bound if self.op == "==" else None
        if isinstance(value, float) and math.isnan(value):
            return None
        return bool(_OPS[self.op](value, self.bound))

    def __str__(self) -> str:
        bound = self.bound if isinstance(self.bound, str) else f"{self.bound:g}"
        return f"{self.op} {bound} (#{self.issue})"


def at_least(bound: float, issue: int) -> Target:
    return Target(">=", bound, issue)


def at_most(bound: float, issue: int) -> Target:
    return Target("<=", bound, issue)


@dataclass(frozen=True)
class Row:
    """One figure of a workload: ``id`` (unique on the page, the anchor docs link to),
    what it is, its value and unit, the target an issue sets (if any) and the command that
    reproduces it (None: the workload's own command)."""

    id: str
    name: str
    value: float | int | str
    unit: str = ""
    target: Target | None = None
    command: str | None = None

    def __post_init__(self) -> None:
        if not ROW_ID.match(self.id):
            raise ValueError(f"row id {self.id!r} is not lowercase words joined by . - _")


@dataclass(frozen=True)
class Workload:
    """A group of rows measured together: one table of the page."""

    name: str
    title: str
    about: str
    rows: Callable[[], list[Row]]

    @property
    def command(self) -> str:
        """The command that re-runs this workload and replaces its table in the page."""
        return f"make bench WORKLOAD={self.name}"


def load(name: str) -> Workload:
    """The workload of module ``tools/bench/<name>.py``."""
    if name not in WORKLOADS:
        raise KeyError(f"unknown workload {name!r} (known: {', '.join(WORKLOADS)})")
    workload = importlib.import_module(f"tools.bench.{name}").WORKLOAD
    if workload.name != name:
        raise ValueError(f"tools/bench/{name}.py declares workload {workload.name!r}")
    return workload


def fmt(value: float | int | str, digits: int = 3) -> str:
    """A value as the page shows it: integers as they are, floats to ``digits``
    significant digits (at least the integer part), strings unchanged."""
    if isinstance(value, (bool, str)):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if math.isnan(value):
        return "n/a"
    if value != 0 and abs(value) >= 10**digits:
        return f"{value:.0f}"
    return f"{value:.{digits}g}"
