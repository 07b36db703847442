"""The full alpha-level bands of a scenario as a file: MCAP (the node's topics, read by the
bag tools) or the CSV table of ``fuzzy-hdc simulate -o run.csv``."""

from __future__ import annotations

import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.solver import signals
from fuzzy_hdc_ros.solver.integrate import Solution

#: --bands value -> file suffix
FORMATS = {"mcap": ".mcap", "table": ".csv"}


def check_writable(fmt: str) -> None:
    """Fail before a sweep starts if its bands cannot be written (MCAP needs the message
    definitions of the node's topics installed)."""
    if fmt == "mcap":
        from fuzzy_hdc_ros.bag.msgdefs import message_definition

        for type_name in ("std_msgs/msg/Float64MultiArray", "std_msgs/msg/Float64"):
            message_definition(type_name)


def bands_path(directory: str | Path, key: str, fmt: str) -> Path:
    return Path(directory) / f"{key}{FORMATS[fmt]}"


def write_bands(
    path: Path, scenario: Mapping[str, Any], result: Mapping[str, Any], fmt: str
) -> Path | None:
    """Write the bands of one run (``result["x"]``) atomically; None if the run has none."""
    from fuzzy_hdc_ros.offline.output import write_bag, write_csv

    x = result.get("x")
    if x is None or len(x) == 0:
        return None
    n = x.shape[1]
    sol = Solution(
        t=np.asarray(result["t"]),
        x=x,
        branches=np.full((len(x), n), -1, dtype=np.int8),
        counts=np.zeros((n, 3), dtype=np.int64),
        levels=alpha_levels(x.shape[2]),
        state_names=tuple(result["meta"]["state_names"]),
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}{path.suffix}")
    try:
        if fmt == "mcap":
            inputs = [signals.parse(scenario["input"])]
            write_bag(sol, inputs, tmp)
        else:
            write_csv(sol, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
