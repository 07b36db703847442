"""Offline results to files: the CSV table of INTERFACE.md and alpha-band plots."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fuzzy_hdc_ros.solver.integrate import Solution

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.bands import BandData
from fuzzy_hdc_ros.solver.signals import Signal


def csv_header(state_names: Sequence[str], k: int) -> list[str]:
    """``t`` then ``<state>_lower_<k>``, ``<state>_upper_<k>`` per state and level."""
    cols = ["t"]
    for name in state_names:
        for j in range(k):
            cols += [f"{name}_lower_{j}", f"{name}_upper_{j}"]
    return cols


def write_csv(sol: Solution, path: str | Path) -> Path:
    """Write the solution as CSV (17 significant digits: values round-trip exactly)."""
    s, n, k, _ = sol.x.shape
    table = np.concatenate([sol.t[:, None], sol.x.reshape(s, n * k * 2)], axis=1)
    path = Path(path)
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(csv_header(sol.state_names, k)) + "\n")
        np.savetxt(fh, table, delimiter=",", fmt="%.17g")
    return path


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """Header and data of a CSV written by :func:`write_csv`."""
    with Path(path).open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def band_data(
    sol: Solution, inputs: Sequence[Signal] = (), setpoint: np.ndarray | None = None
) -> tuple[BandData, str]:
    """The solution as plottable bands (and the label of its first input); ``setpoint``: a
    closed loop's position setpoint at the solution's samples."""
    from fuzzy_hdc_ros.bag.bands import BandData, Bands

    data = BandData(alpha_levels=sol.levels)
    for i, name in enumerate(sol.state_names):
        data.states[name] = Bands(name, sol.t, sol.x[:, i, :, 0], sol.x[:, i, :, 1])
    label = "input"
    if inputs:
        u = np.array([inputs[0](t) for t in sol.t])
        data.voltage = Bands("input", sol.t, u[:, None], u[:, None], mean=u)
        label = f"input {inputs[0].text}"
    if setpoint is not None:
        r = np.asarray(setpoint, dtype=float)
        data.setpoint = Bands("setpoint", sol.t, r[:, None], r[:, None], mean=r)
    return data, label


def plot_solution(
    sol: Solution,
    path: str | Path,
    title: str = "",
    inputs: Sequence[Signal] = (),
    overlay: Solution | None = None,
    labels: tuple[str, str] = ("", "extension"),
    setpoint: np.ndarray | None = None,
) -> Path:
    """Alpha-bands of every state with their deviation from the core and support widths
    (log scale), and the first input; ``overlay`` (e.g. the extension method's attainable
    set) drawn over them, ``setpoint`` (a closed loop's, at the samples) over the position."""
    from fuzzy_hdc_ros.offline.plotting import plot_bands

    data, label = band_data(sol, inputs, setpoint)
    over = band_data(overlay)[0] if overlay is not None else None
    return plot_bands(
        data, path, title=title, xlabel="t [s]", input_label=label, overlay=over, labels=labels
    )


def write_bag(
    sol: Solution,
    inputs: Sequence[Signal],
    path: str | Path,
    custom_data: dict[str, str] | None = None,
) -> Path:
    """The solution as an MCAP bag with the node's topics and layout (log time = model time):
    bounds per state, ``alpha_levels`` and ``applied_valve_voltage`` (the first input);
    ``custom_data`` goes to its metadata."""
    from fuzzy_hdc_ros.bag.writer import BagWriter
    from fuzzy_hdc_ros.interface import topics, wire

    path = Path(path)
    alpha, voltage = f"/{topics.ALPHA_LEVELS}", f"/{topics.APPLIED_VALVE_VOLTAGE}"
    bounds = [f"/{t}" for t in topics.bounds_topics(sol.state_names)]
    prefix = wire.bounds_prefix(sol.x.shape[2])
    # like the CSV output: -o replaces the file
    with BagWriter(path, overwrite=True, custom_data=custom_data) as w:
        w.add_topic(alpha, topics.MULTIARRAY, latched=True)
        w.add_topic(voltage, topics.FLOAT64)
        for name in bounds:
            w.add_topic(name, topics.MULTIARRAY)
        w.write(alpha, wire.alpha_message(sol.levels), 0)
        names = [voltage] * bool(inputs) + bounds
        data: list[bytes] = []
        times: list[int] = []
        for s, t in enumerate(sol.t):
            if inputs:
                data.append(wire.float64(inputs[0](t)))
            data += [prefix + sol.x[s, i].tobytes() for i in range(len(bounds))]
            times += [round(t * 1e9)] * len(names)
        w.write_batch(names * len(sol.t), data, times)
    return path
