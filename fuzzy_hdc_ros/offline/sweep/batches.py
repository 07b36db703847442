"""Scenarios grouped into Dask tasks: the sizes of the groups and the task that runs one.

A Dask task costs the client, the scheduler and the worker a few milliseconds whatever it
does, so a sweep of short scenarios runs them several to a task. The sizes follow guided
self-scheduling: each batch takes ``1 / (BATCHES_PER_SLOT * slots)`` of the scenarios not yet
batched, so the first batches are large (few tasks) and the last ones single scenarios (no
worker is left with a long batch while the others idle at the end). ``max_batch`` bounds
what a killed worker or client can take with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fuzzy_hdc_ros.errors import FuzzyHdcError

#: batches per worker thread that each share of the remaining scenarios is cut into
BATCHES_PER_SLOT = 2
#: scenarios per task at most: a bound on the work a killed worker takes with it
MAX_BATCH = 50

Task = Callable[[Mapping[str, Any], bool, str], Mapping[str, Any]]
#: what a batch returns per scenario: (the task's result, None) or (None, the error's text)
Outcome = tuple[Mapping[str, Any] | None, str | None]


def batch_sizes(n: int, slots: int, max_batch: int = MAX_BATCH) -> list[int]:
    """Sizes of consecutive batches that cover ``n`` scenarios on ``slots`` worker threads:
    non-increasing, each ``ceil(rest / (BATCHES_PER_SLOT * slots))`` but at most
    ``max_batch``."""
    if n < 0 or slots < 1 or max_batch < 1:
        raise ValueError(f"batch_sizes needs n >= 0, slots >= 1, max_batch >= 1: {n, slots}")
    sizes: list[int] = []
    rest = n
    while rest > 0:
        size = min(max_batch, math.ceil(rest / (BATCHES_PER_SLOT * slots)))
        sizes.append(size)
        rest -= size
    return sizes


def split(items: Sequence[Any], sizes: Sequence[int]) -> list[list[Any]]:
    """``items`` cut into consecutive lists of ``sizes`` (which sum to ``len(items)``)."""
    if sum(sizes) != len(items):
        raise ValueError(f"batch sizes sum to {sum(sizes)}, not {len(items)}")
    out, start = [], 0
    for size in sizes:
        out.append(list(items[start : start + size]))
        start += size
    return out


def run_batch(
    task: Task, items: Sequence[tuple[Mapping[str, Any], bool]], version: str
) -> list[Outcome]:
    """Run ``task(scenario, bands, version)`` for each item, on a worker.

    A batch of one raises what its task raises (Dask retries it). In a larger batch an
    exception of one scenario (an infrastructure error: a scenario's own failures are
    results) is returned as its text and the others still run; the client runs that
    scenario again as a task of its own.
    """
    if len(items) == 1:
        scenario, bands = items[0]
        return [(task(scenario, bands, version), None)]
    out: list[Outcome] = []
    for scenario, bands in items:
        try:
            out.append((task(scenario, bands, version), None))
        except Exception as exc:  # returned: the client runs it again alone
            out.append((None, one_line(exc)))
    return out


def one_line(exc: BaseException) -> str:
    """The error on one line: the message of the package's own errors, else
    ``Type: message``."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if isinstance(exc, FuzzyHdcError) else f"{type(exc).__name__}: {text}"
