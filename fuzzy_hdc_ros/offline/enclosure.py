"""How well one run's cuts enclose another's: the gap between a gH solution and the attainable
set (the uncertainty study, docs/UNCERTAINTY.md, and the sweep table's ``contain0``/``ratio0``
columns, docs/SWEEPS.md)."""

from __future__ import annotations

import math

import numpy as np

#: containment is checked to this tolerance, relative to 1 + the inner cut's magnitude
RELATIVE_TOLERANCE = 1e-12


def cut_gap(outer: np.ndarray, inner: np.ndarray) -> tuple[float, float]:
    """Compare two runs' cuts of one state at one level, sampled at the same times.

    ``outer`` and ``inner`` are ``(S, 2)`` arrays of lower and upper bounds. Returns the share
    of the S times at which ``outer`` contains ``inner`` (to :data:`RELATIVE_TOLERANCE` of
    ``1 + max |inner|``), and the median of width(outer) / width(inner) over the times at
    which ``inner`` is wider than that tolerance (NaN when it never is). Both are NaN for
    S = 0.
    """
    outer, inner = np.asarray(outer, float), np.asarray(inner, float)
    if outer.shape != inner.shape or outer.ndim != 2 or outer.shape[1] != 2:
        raise ValueError(f"cut_gap needs two (S, 2) arrays, got {outer.shape} and {inner.shape}")
    if len(inner) == 0:
        return math.nan, math.nan
    with np.errstate(invalid="ignore", over="ignore"):
        scale = RELATIVE_TOLERANCE * (1.0 + np.abs(inner).max())
        inside = (outer[:, 0] <= inner[:, 0] + scale) & (outer[:, 1] >= inner[:, 1] - scale)
        w_in = inner[:, 1] - inner[:, 0]
        w_out = outer[:, 1] - outer[:, 0]
        ok = w_in > scale
        ratio = float(np.median(w_out[ok] / w_in[ok])) if ok.any() else math.nan
    return float(inside.mean()), ratio
