"""Assertions on the bands of a :class:`~.bands.History` (hand-written: pytest has nothing on
fuzzy numbers). Each raises AssertionError with what was outside what, when (model time)
and at which alpha level: the first, the worst and the last instant that failed.

- :func:`assert_within`: the cut lies inside ``[lo, hi]`` at every instant of a window;
- :func:`assert_settles`: the cut enters ``target +- tol`` and stays there to the end
  (by a given time); :func:`settling_time` is the time it enters for good;
- :func:`assert_contains`: the cut holds given values (a crisp reference, a measurement);
- :func:`assert_width_below`: the cut is never wider than a bound.

``after`` and ``before`` bound the window in model seconds (both ends included).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from fuzzy_hdc_ros.testing.bands import History

#: units of the states of the models (a name not here is shown without unit)
UNITS = {"position": "m", "velocity": "m/s", "pressure_a": "Pa", "pressure_b": "Pa"}


def _g(x: float) -> str:
    return f"{x:.6g}"


def _unit(h: History) -> str:
    u = UNITS.get(h.name, "")
    return f" {u}" if u else ""


def _window(h: History, after: float, before: float) -> History:
    w = h.between(after, before)
    if len(w) == 0:
        span = f"{_g(h.t[0])} .. {_g(h.t[-1])} s" if len(h) else "no instant at all"
        raise AssertionError(
            f"{h.name}: no published state with {_g(after)} <= t <= {_g(before)} s "
            f"(the history holds {span})"
        )
    return w


def _level(alpha: float) -> str:
    return f"the alpha = {alpha:g} cut"


def _where(w: History, i: int, lo: np.ndarray, hi: np.ndarray, why: str) -> str:
    return f"t = {_g(w.t[i])} s: [{_g(lo[i])}, {_g(hi[i])}]{why}"


def _report(
    w: History, bad: np.ndarray, miss: np.ndarray, lo: np.ndarray, hi: np.ndarray,
    why: Callable[[int], str],
) -> str:  # fmt: skip
    """The first, worst (largest ``miss``) and last failing instants of ``bad``."""
    idx = np.flatnonzero(bad)
    first, last = int(idx[0]), int(idx[-1])
    worst = int(idx[np.argmax(miss[idx])])
    parts = [f"first at {_where(w, first, lo, hi, why(first))}"]
    if worst not in (first, last):
        parts.append(f"worst at {_where(w, worst, lo, hi, why(worst))}")
    if last != first:
        parts.append(f"last at {_where(w, last, lo, hi, why(last))}")
    return "; ".join(parts)


def _span(w: History) -> str:
    return f"{len(w)} instants, t = {_g(w.t[0])} .. {_g(w.t[-1])} s"


def assert_within(
    history: History, lo: float, hi: float, alpha: float = 0.0,
    after: float = -math.inf, before: float = math.inf,
) -> None:  # fmt: skip
    """Every cut at ``alpha`` with ``after <= t <= before`` lies inside ``[lo, hi]``."""
    __tracebackhide__ = True
    w = _window(history, after, before)
    clo, chi = w.cut(alpha)
    below, above = lo - clo, chi - hi
    bad = (below > 0) | (above > 0)
    if not bad.any():
        return
    u = _unit(w)

    def why(i: int) -> str:
        if below[i] > 0 and above[i] > 0:
            return f", {_g(below[i])}{u} below and {_g(above[i])}{u} above"
        if below[i] > 0:
            return f", {_g(below[i])}{u} below {_g(lo)}"
        return f", {_g(above[i])}{u} above {_g(hi)}"

    miss = np.maximum(below, above)
    raise AssertionError(
        f"{w.name}: {_level(alpha)} leaves [{_g(lo)}, {_g(hi)}]{u} at {int(bad.sum())} of "
        f"{_span(w)}; {_report(w, bad, miss, clo, chi, why)}"
    )


def settling_time(
    history: History, lo: float, hi: float, alpha: float = 0.0, after: float = -math.inf
) -> float | None:
    """The model time from which every cut at ``alpha`` (with ``t >= after``) lies inside
    ``[lo, hi]`` to the end of the history; None when the last one does not."""
    w = history.between(after)
    if len(w) == 0:
        return None
    clo, chi = w.cut(alpha)
    bad = np.flatnonzero((clo < lo) | (chi > hi))
    if len(bad) == 0:
        return float(w.t[0])
    if bad[-1] == len(w) - 1:
        return None
    return float(w.t[bad[-1] + 1])


def assert_settles(
    history: History, target: float, tol: float, alpha: float = 0.0,
    by: float | None = None, after: float = -math.inf,
) -> float:  # fmt: skip
    """The cut at ``alpha`` enters ``[target - tol, target + tol]`` and stays there to the
    end of the history (at the latest at model time ``by``); returns the settling time."""
    __tracebackhide__ = True
    lo, hi = target - tol, target + tol
    w = _window(history, after, math.inf)
    u = _unit(w)
    t_settle = settling_time(w, lo, hi, alpha)
    what = f"{w.name}: {_level(alpha)} {{}} {_g(target)} +- {_g(tol)}{u} ([{_g(lo)}, {_g(hi)}])"
    if t_settle is None:
        clo, chi = w.cut(alpha)
        n = len(w) - 1
        sides = [f"{_g(lo - clo[n])}{u} below"] if clo[n] < lo else []
        sides += [f"{_g(chi[n] - hi)}{u} above"] if chi[n] > hi else []
        out = " and ".join(sides)
        raise AssertionError(
            what.format("does not settle within")
            + f": at the end of the history, t = {_g(w.t[n])} s, it is "
            f"[{_g(clo[n])}, {_g(chi[n])}], {out}"
        )
    if by is not None and t_settle > by:
        clo, chi = w.cut(alpha)
        i = int(np.searchsorted(w.t, t_settle)) - 1
        raise AssertionError(
            what.format("settles within")
            + f" only at t = {_g(t_settle)} s, later than {_g(by)} s; the last instant "
            f"outside: {_where(w, i, clo, chi, '')}"
        )
    return t_settle


def assert_contains(
    history: History, values: float | np.ndarray | Callable[[np.ndarray], np.ndarray],
    alpha: float = 0.0, after: float = -math.inf, before: float = math.inf, tol: float = 0.0,
) -> None:  # fmt: skip
    """The cut at ``alpha``, widened by ``tol`` on each side, holds ``values`` at every
    instant of the window: a number, an array (one value per instant of the whole history),
    or a function of the model time (array in, array out)."""
    __tracebackhide__ = True
    full = np.asarray(values(history.t) if callable(values) else values, dtype=float)
    if full.ndim == 0:
        full = np.full(history.t.shape, float(full))
    if full.shape != history.t.shape:
        raise ValueError(f"{len(full)} values for {len(history)} instants of {history.name}")
    keep = (history.t >= after) & (history.t <= before)
    w = _window(history, after, before)
    v = full[keep]
    clo, chi = w.cut(alpha)
    below, above = clo - tol - v, v - chi - tol
    bad = (below > 0) | (above > 0)
    if not bad.any():
        return
    u = _unit(w)

    def why(i: int) -> str:
        side = f"{_g(below[i])}{u} below the cut" if below[i] > 0 else f"{_g(above[i])}{u} above"
        return f" misses {_g(v[i])}, {side}"

    raise AssertionError(
        f"{w.name}: {_level(alpha)} misses the expected value at {int(bad.sum())} of "
        f"{_span(w)}; {_report(w, bad, np.maximum(below, above), clo, chi, why)}"
    )


def assert_width_below(
    history: History, width: float, alpha: float = 0.0,
    after: float = -math.inf, before: float = math.inf,
) -> None:  # fmt: skip
    """The cut at ``alpha`` is never wider than ``width`` in the window."""
    __tracebackhide__ = True
    w = _window(history, after, before)
    clo, chi = w.cut(alpha)
    excess = (chi - clo) - width
    bad = excess > 0
    if not bad.any():
        return
    u = _unit(w)

    def why(i: int) -> str:
        return f", {_g(chi[i] - clo[i])}{u} wide"

    raise AssertionError(
        f"{w.name}: {_level(alpha)} is wider than {_g(width)}{u} at {int(bad.sum())} of "
        f"{_span(w)}; {_report(w, bad, excess, clo, chi, why)}"
    )
