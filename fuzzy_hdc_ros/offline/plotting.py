"""Alpha-level bands as a figure: wraps matplotlib (Agg backend); support lightest, core darkest.

Each state gets three panels side by side: the bands as they are, the same bands minus the
core midpoint (the deviation from the core: a band of a millimetre on a stroke of 0.2 m is a
line in the first panel and fills the second), and the support width on a log axis clipped
to the decades the data span. One legend above the panels (outside the data), time tick
labels on every panel.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.bag.bands import BandData, Bands
from fuzzy_hdc_ros.interface.topics import STATES

#: axis units of the bounds topics (the models' StateInfo units; importing the models here
#: would compile them)
_UNITS = dict(zip(STATES, ("m", "m/s", "Pa", "Pa"), strict=True))
#: the most decades a support-width axis spans below its largest value (the paper's rule 1
#: grows over 13 in 20 s), and the share of the time below its lower end (short dips)
MAX_DECADES, DIP_SHARE = 14, 0.01
#: a deviation panel shows the band's reach over this share of the time (spikes cut)
ZOOM_SHARE = 0.98
#: colours of the overlay (e.g. the attainable set) and of the setpoint
OVERLAY_COLOR, SETPOINT_COLOR = "tab:orange", "black"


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

    One row per state: the bands (support lightest ... core darkest), their deviation from
    the core midpoint, and the support width on a log scale (growth rates and floors become
    visible); a last row with the input. ``overlay`` (e.g. the attainable set of the
    extension method) is drawn over the bands as lines (its support dashed, its core dotted),
    its deviation from *our* core midpoint beside them and its support width beside ours;
    ``labels`` name the two. ``data.setpoint`` (a closed loop's position setpoint) is drawn
    over the position bands.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [s for s in STATES if s in data.states]
    rows = len(panels) + (1 if data.voltage is not None else 0)
    height = 2.3 * rows + 1.2
    fig, axes = plt.subplots(
        rows, 3, sharex="col", figsize=(15, height), squeeze=False,
        gridspec_kw={"width_ratios": (2.4, 1.5, 1.0)},
    )  # fmt: skip
    cmap = matplotlib.colormaps["Blues"]
    ours, theirs = labels
    handles: dict[str, object] = {}
    for row, state in enumerate(panels):
        ax, dax, wax = axes[row]
        b = data.states[state]
        unit = _UNITS.get(state, "-")
        mid = 0.5 * (b.lower[:, -1] + b.upper[:, -1])
        levels = _levels(data, b)
        for j, level in enumerate(levels):
            shade = cmap(0.25 + 0.7 * float(level))
            for a, off in ((ax, 0.0), (dax, mid)):
                h = a.fill_between(b.t, b.lower[:, j] - off, b.upper[:, j] - off, color=shade,
                                   linewidth=0, step="mid")  # fmt: skip
            if j == 0:
                handles.setdefault(f"{ours} support (α={level:g})".strip(), h)
            elif j == len(levels) - 1:
                handles.setdefault(f"{ours} core (α={level:g})".strip(), h)
        # the core midpoint as a line: bands of zero width (crisp stretches) stay visible
        (h,) = ax.plot(b.t, mid, color=cmap(1.0), linewidth=0.8)
        handles.setdefault("core midpoint", h)
        dax.axhline(0.0, color=cmap(1.0), linewidth=0.8)
        reach = [b.lower - mid[:, None], b.upper - mid[:, None]]
        widths = [_widths(wax, b, "tab:blue")]
        if overlay is not None and state in overlay.states:
            o = overlay.states[state]
            o_mid = np.interp(o.t, b.t, mid)
            reach += [np.interp(b.t, o.t, side[:, j] - o_mid)[:, None]
                      for side in (o.lower, o.upper) for j in (0, -1)]  # fmt: skip
            for ends, style, what in ((0, "--", "support"), (-1, ":", "core")):
                for side in (o.lower, o.upper):
                    (h,) = ax.plot(o.t, side[:, ends], color=OVERLAY_COLOR, linestyle=style,
                                   linewidth=1.0)  # fmt: skip
                    dax.plot(o.t, side[:, ends] - o_mid, color=OVERLAY_COLOR, linestyle=style,
                             linewidth=1.0)  # fmt: skip
                handles.setdefault(f"{theirs} {what}", h)
            widths.append(_widths(wax, o, OVERLAY_COLOR))
            handles.setdefault(f"{ours or 'bands'} support width", widths[0])
            handles.setdefault(f"{theirs} support width", widths[1])
        _zoom(dax, np.concatenate(reach, axis=1))
        if state == "position" and data.setpoint is not None:
            s = data.setpoint
            t_end = max(float(b.t[-1]), float(s.t[-1]))
            (h,) = ax.step(np.r_[s.t, t_end], np.r_[s.mean, s.mean[-1]], where="post",
                           color=SETPOINT_COLOR, linestyle="--", linewidth=0.9)  # fmt: skip
            handles.setdefault("setpoint", h)
        _clip_decades(wax, [b, *([overlay.states[state]] if _has(overlay, state) else [])])
        ax.set_ylabel(f"{state} [{unit}]")
        dax.set_ylabel(f"{state} − core midpoint [{unit}]", fontsize="small")
        wax.set_ylabel(f"support width [{unit}]", fontsize="small")
        for a in (ax, dax, wax):
            a.grid(alpha=0.3)
    if data.voltage is not None:
        ax = axes[-1, 0]
        v = data.voltage
        ax.fill_between(v.t, v.lower[:, 0], v.upper[:, 0], color="0.85", linewidth=0, step="mid")
        ax.plot(v.t, v.mean, color="tab:red", linewidth=0.8)
        ax.set_ylabel(input_label)
        ax.grid(alpha=0.3)
        for a in axes[-1, 1:]:
            a.axis("off")
    last = len(panels) - 1
    from matplotlib.ticker import MaxNLocator

    for a in axes[:, 1:].flat:  # one time span in every column; fewer ticks where narrow
        a.set_xlim(axes[0, 0].get_xlim())
    axes[0, 2].xaxis.set_major_locator(MaxNLocator(nbins=4))
    for a in axes.flat:
        a.tick_params(labelbottom=True)  # every panel its time ticks (sharex hides them)
    for a in (axes[-1, 0], *axes[last, 1:]):
        a.set_xlabel(xlabel)
    ncol = min(len(handles), 6)
    lines = math.ceil(len(handles) / ncol)
    # the panels first (a suptitle would take part in tight_layout), then legend and title
    # in the room left above them
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - (0.3 + 0.25 * lines + 0.4 * bool(title)) / height))
    panels_top = max(a.get_position().y1 for a in axes.flat if a.axison)
    fig.legend(
        list(handles.values()), list(handles), loc="lower center", ncol=ncol,
        bbox_to_anchor=(0.5, panels_top + 0.22 / height), fontsize="small", frameon=False,
    )  # fmt: skip
    if title:
        fig.suptitle(title, y=1.0 - 0.08 / height, va="top")
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def zoom_limit(deviation: np.ndarray, share: float = ZOOM_SHARE) -> float | None:
    """Half-height of a deviation panel, from the bounds minus the core midpoint
    ``(N, M)`` (N times): the ``share`` quantile over time of their reach, with a margin (a
    spike at an end stop, a fraction of the time, would flatten the rest); None when the
    bands have no width."""
    reach = np.nanmax(np.abs(deviation), axis=1)
    reach = reach[np.isfinite(reach)]
    if reach.size == 0 or not reach.max() > 0:
        return None
    return 1.15 * float(np.quantile(reach, share))


def _zoom(ax, deviation: np.ndarray) -> None:
    """Limit a deviation panel to :func:`zoom_limit`, saying so when that clips a spike."""
    lim = zoom_limit(deviation)
    if lim is None or not lim > 0:
        return
    ax.set_ylim(-lim, lim)
    peak = float(np.nanmax(np.abs(deviation)))
    if peak > lim:
        ax.set_title(f"zoom: {100 * ZOOM_SHARE:g} % of the time; peaks to ±{peak:.2g} cut",
                     loc="right", fontsize="x-small")  # fmt: skip


def _has(data: BandData | None, state: str) -> bool:
    return data is not None and state in data.states


def _levels(data: BandData, b: Bands) -> np.ndarray:
    k = b.lower.shape[1]
    levels = data.alpha_levels
    if levels is None or len(levels) != k:
        levels = np.linspace(0.0, 1.0, k)
    return np.asarray(levels, dtype=float)


def _widths(ax, b: Bands, color: str):
    """Support width over time on a log axis (zero widths left out: log of 0)."""
    w = b.upper[:, 0] - b.lower[:, 0]
    (h,) = ax.plot(b.t, np.where(w > 0, w, np.nan), linewidth=0.9, color=color)
    ax.set_yscale("log")
    return h


def decade_limits(
    widths: np.ndarray, max_decades: int = MAX_DECADES, share: float = DIP_SHARE
) -> tuple[float, float] | None:
    """The log axis of ``widths``: whole decades from the ``share`` quantile of the positive
    finite values (a dip that lasts a moment, a band pinched to 1e-9 Pa at an end stop for
    a few samples, would stretch the axis over empty decades) to the largest, with a decade
    more where a value would sit on the frame, and at most ``max_decades``; None when there
    is no such value."""
    w = widths[np.isfinite(widths) & (widths > 0)]
    if w.size == 0:
        return None
    top, bottom = float(w.max()), float(np.quantile(w, share))
    hi, lo = math.ceil(math.log10(top)), math.floor(math.log10(bottom))  # decades
    hi += 1 if 10.0**hi < 1.1 * top else 0  # a value on the frame is not seen: a decade more
    lo -= 1 if bottom < 1.1 * 10.0**lo else 0
    lo = max(lo, hi - max_decades)
    return 10.0**lo, 10.0**hi


def _clip_decades(ax, bands: list[Bands]) -> None:
    lim = decade_limits(np.concatenate([b.upper[:, 0] - b.lower[:, 0] for b in bands]))
    if lim is not None:
        ax.set_ylim(*lim)
