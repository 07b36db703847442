"""States against their physical ranges (``ModelSpec.physical_ranges``): the check of a
running state or of a whole run's samples, as one line naming the state, its support and
the range it left."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fuzzy_hdc_ros.models.base import ModelSpec


def velocity_allowance(
    model: ModelSpec,
    params: object,
    v_now: np.ndarray,
    t: np.ndarray,
    peak: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Per sample the largest |velocity| so far, each past value fading at
    ``ModelSpec.range_memory`` (1/s); ``peak``: (value, time) of the allowance before the
    first sample."""
    rate = 0.0 if model.range_memory is None else float(model.range_memory(params))
    out = np.empty(len(v_now))
    v, t_prev = peak
    for j, (vj, tj) in enumerate(zip(v_now.tolist(), t.tolist(), strict=True)):
        v = max(vj, v * math.exp(-rate * max(tj - t_prev, 0.0)))
        t_prev = tj
        out[j] = v
    return out


def _state_fault(
    model: ModelSpec,
    params: object,
    x: np.ndarray,
    inputs_abs: Sequence[float],
    t: float,
    peak: tuple[float, float],
) -> tuple[str | None, tuple[float, float]]:
    """:func:`range_fault` for one state, in plain floats (the device's running check)."""
    if model.physical_ranges is None:
        return None, peak
    support = x[:, 0].tolist()  # (n, 2): the support holds every cut
    v = max(abs(support[1][0]), abs(support[1][1])) if model.n_states > 1 else 0.0
    rate = 0.0 if model.range_memory is None else float(model.range_memory(params))
    v = max(v, peak[0] * math.exp(-rate * max(t - peak[1], 0.0)))
    ranges = model.physical_ranges(params, v, [float(u) for u in inputs_abs])
    for info, (lo, hi), (s_lo, s_hi) in zip(model.states, ranges, support, strict=True):
        if s_lo < lo or s_hi > hi:
            u = info.unit
            return (
                f"{info.name} support [{s_lo:.4g}, {s_hi:.4g}] {u} at t = {t:.6g} s is outside "
                f"its physical range [{float(lo):.4g}, {float(hi):.4g}] {u}"
            ), (v, t)
    return None, (v, t)


def range_fault(
    model: ModelSpec,
    params: object,
    x: np.ndarray,
    inputs_abs: np.ndarray | Sequence[float],
    t: np.ndarray | float,
    peak: tuple[float, float] = (0.0, 0.0),
) -> tuple[str | None, tuple[float, float]]:
    """(None when every state's support in ``x`` (one state (n, K, 2), or samples
    (T, n, K, 2) at times ``t``) lies within its physical range, else the first violation:
    ``pressure_a support [lo, hi] Pa at t = ... s is outside its physical range [a, b] Pa``;
    the velocity allowance (value, time) after ``x``). ``inputs_abs``: |input| per input,
    (n_in,) or per sample (T, n_in); ``peak``: the allowance before ``x``
    (:func:`velocity_allowance`)."""
    if x.ndim == 3:
        return _state_fault(model, params, x, inputs_abs, float(t), peak)  # type: ignore[arg-type]
    xs = x
    times = np.broadcast_to(np.atleast_1d(np.asarray(t, dtype=float)), (len(xs),))
    if model.physical_ranges is None:
        return None, peak
    v_now = np.max(np.abs(xs[:, 1]), axis=(1, 2)) if model.n_states > 1 else np.zeros(len(xs))
    v_abs = velocity_allowance(model, params, v_now, times, peak)
    after = (float(v_abs[-1]), float(times[-1]))
    inputs = np.broadcast_to(np.asarray(inputs_abs, dtype=float), (len(xs), len(model.inputs)))
    ranges = model.physical_ranges(params, v_abs, inputs)
    for i, (info, (lo, hi)) in enumerate(zip(model.states, ranges, strict=True)):
        lo_b, hi_b = np.broadcast_to(lo, (len(xs),)), np.broadcast_to(hi, (len(xs),))
        bad = np.nonzero((xs[:, i, 0, 0] < lo_b) | (xs[:, i, 0, 1] > hi_b))[0]
        if len(bad) == 0:
            continue
        j = int(bad[0])
        s_lo, s_hi = float(xs[j, i, 0, 0]), float(xs[j, i, 0, 1])
        u = info.unit
        return (
            f"{info.name} support [{s_lo:.4g}, {s_hi:.4g}] {u} at t = {float(times[j]):.6g} s "
            f"is outside its physical range [{float(lo_b[j]):.4g}, {float(hi_b[j]):.4g}] {u}"
        ), after
    return None, after
