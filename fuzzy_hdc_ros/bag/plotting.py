"""Alpha-level bands as a figure: wraps matplotlib (Agg backend); support lightest, core darkest."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.bag.bands import BandData
from fuzzy_hdc_ros.interface.topics import STATES

#: axis units of the bounds topics (the models' StateInfo units; importing the models here
#: would compile them)
_UNITS = dict(zip(STATES, ("m", "m/s", "Pa", "Pa"), strict=True))


def plot_bands(
    data: BandData,
    out: str | Path,
    title: str = "",
    dpi: int = 110,
    xlabel: str = "time since bag start [s]",
    input_label: str = "applied U [-]",
    overlay: BandData | None = None,
    labels: tuple[str, str] = ("", "extension"),
) -> Path:
    """Write a PNG (or any format matplotlib infers from the suffix); returns its path.

    One row per state: the bands (support lightest ... core darkest) and, beside them, the
    support width on a log scale (growth rates and floors become visible). ``overlay`` (e.g.
    the attainable set of the extension method) is drawn over the bands as lines (its support
    dashed, its core dotted) and its support width beside ours; ``labels`` name the two.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [s for s in STATES if s in data.states]
    rows = len(panels) + (1 if data.voltage is not None else 0)
    fig, axes = plt.subplots(
        rows, 2, sharex=True, figsize=(12, 2.3 * rows + 0.6), squeeze=False,
        gridspec_kw={"width_ratios": (2.6, 1.0)},
    )  # fmt: skip
    cmap = matplotlib.colormaps["Blues"]
    ours, theirs = labels
    for row, state in enumerate(panels):
        ax, wax = axes[row]
        b = data.states[state]
        k = b.lower.shape[1]
        levels = data.alpha_levels
        if levels is None or len(levels) != k:
            levels = np.linspace(0.0, 1.0, k)
        for j in range(k):
            shade = 0.25 + 0.7 * float(levels[j])
            label = None
            if j == 0:
                label = f"{ours} support (α={levels[0]:g})".strip()
            elif j == k - 1:
                label = f"{ours} core (α={levels[-1]:g})".strip()
            ax.fill_between(
                b.t, b.lower[:, j], b.upper[:, j], color=cmap(shade), linewidth=0, label=label,
                step="mid",
            )  # fmt: skip
        # the core midpoint as a line: bands of zero width (crisp stretches) stay visible
        ax.plot(b.t, 0.5 * (b.lower[:, -1] + b.upper[:, -1]), color=cmap(1.0), linewidth=0.8)
        _widths(wax, b, ours or "support width", "tab:blue")
        if overlay is not None and state in overlay.states:
            o = overlay.states[state]
            for ends, style, what in ((0, "--", "support"), (-1, ":", "core")):
                ax.plot(o.t, o.lower[:, ends], color="tab:orange", linestyle=style,
                        linewidth=1.0, label=f"{theirs} {what}")  # fmt: skip
                ax.plot(o.t, o.upper[:, ends], color="tab:orange", linestyle=style, linewidth=1.0)
            _widths(wax, o, theirs, "tab:orange")
        ax.set_ylabel(f"{state} [{_UNITS.get(state, '-')}]")
        ax.legend(loc="upper right", fontsize="x-small")
        ax.grid(alpha=0.3)
        wax.set_ylabel(f"support width [{_UNITS.get(state, '-')}]", fontsize="small")
        wax.grid(alpha=0.3)
        if overlay is not None or ours:
            wax.legend(loc="lower right", fontsize="x-small")
    if data.voltage is not None:
        ax, wax = axes[-1]
        v = data.voltage
        ax.fill_between(v.t, v.lower[:, 0], v.upper[:, 0], color="0.85", linewidth=0, step="mid")
        ax.plot(v.t, v.mean, color="tab:red", linewidth=0.8)
        ax.set_ylabel(input_label)
        ax.grid(alpha=0.3)
        wax.axis("off")
    axes[-1, 0].set_xlabel(xlabel)
    axes[len(panels) - 1, 1].set_xlabel(xlabel)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def _widths(ax, b, label: str, color: str) -> None:
    """Support width over time on a log axis (zero widths left out: log of 0)."""
    w = b.upper[:, 0] - b.lower[:, 0]
    ax.plot(b.t, np.where(w > 0, w, np.nan), linewidth=0.9, color=color, label=label)
    ax.set_yscale("log")
