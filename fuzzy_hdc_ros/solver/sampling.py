"""Deterministic samples of the alpha-cuts of uncertain inputs, and the envelope over them.

The attainable set of a fuzzy model at level r is the set of crisp trajectories whose
uncertain inputs (parameters, initial values, the disturbance spread, the picks of the fuzzy
signum) lie in their r-cuts. It is approximated from inside by running finitely many crisp
trajectories: for every level, the vertices of the cut box plus a scrambled Sobol set, the
same unit points mapped into every level's box. A trajectory of level k is attainable at every
level below k too, so the envelope at level k is taken over all samples of levels >= k: the
cuts nest by construction.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.number import cuts_at

#: at most this many uncertain dimensions contribute all their box vertices (2**d per level)
MAX_VERTEX_DIMS = 10


@dataclass(frozen=True)
class Design:
    """S crisp samples: ``level[s]`` (index into the K levels), ``values[s, j]`` (the value of
    uncertain input j), ``picks[s, m]`` (the position in [0, 1] inside the cut of the m-th
    fuzzy signum), and how many of them are box vertices."""

    levels: np.ndarray  # (K,) the alpha levels
    level: np.ndarray  # (S,) int64, ascending
    values: np.ndarray  # (S, d)
    picks: np.ndarray  # (S, m)
    n_vertices: int

    @property
    def size(self) -> int:
        return int(self.level.shape[0])

    def r(self) -> np.ndarray:
        """The alpha level of each sample (S,)."""
        return self.levels[self.level]


def cut_bounds(trapezoid: Sequence[float], r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the r-cuts of the trapezoid (a, b, c, d) (the same numbers
    as the cuts of a fuzzy state or parameter: :func:`~fuzzy_hdc_ros.fuzzy.number.cuts_at`)."""
    a, b, c, d = (float(v) for v in trapezoid)
    r = np.atleast_1d(np.asarray(r, dtype=float))
    if r.size > 1 and np.any(np.diff(r) < 0):
        raise InvalidInputError("levels must be ascending")
    cuts = cuts_at(a, b, c, d, r)
    return cuts[:, 0], cuts[:, 1]


def unit_points(dims: int, n: int, seed: int) -> np.ndarray:
    """``n`` scrambled Sobol points in [0, 1]^dims (deterministic for a seed)."""
    if n <= 0 or dims == 0:
        return np.zeros((max(n, 0), dims))
    from scipy.stats import qmc

    m = int(np.ceil(np.log2(n)))
    pts = qmc.Sobol(dims, scramble=True, seed=seed).random_base2(m)
    return pts[:n]


def design(
    trapezoids: Sequence[Sequence[float]],
    n_picks: int,
    levels: np.ndarray,
    n: int,
    seed: int = 0,
) -> Design:
    """Samples for K ``levels``: per level the box vertices of the uncertain dimensions
    (inputs whose cut at that level has a width, and the signum picks) plus ``n`` Sobol
    points, the same unit points at every level."""
    if n < 0:
        raise InvalidInputError(f"the number of samples must be >= 0, got {n}")
    traps = [tuple(float(v) for v in t) for t in trapezoids]
    d = len(traps)
    dims = d + n_picks
    unc = [j for j, t in enumerate(traps) if t[0] < t[3]] + list(range(d, dims))
    if len(unc) > MAX_VERTEX_DIMS:
        raise InvalidInputError(
            f"{len(unc)} uncertain dimensions: at most {MAX_VERTEX_DIMS} get all their box "
            "vertices; make some inputs crisp"
        )
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=len(unc)))).reshape(-1, len(unc))
    unit = unit_points(dims, n, seed)
    levels = np.asarray(levels, dtype=float)
    lo_all = np.zeros((len(levels), dims))
    hi_all = np.ones((len(levels), dims))
    for j, t in enumerate(traps):
        lo_all[:, j], hi_all[:, j] = cut_bounds(t, levels)
    lv, vals, picks = [], [], []
    n_vert = 0
    for k in range(len(levels)):
        lo, hi = lo_all[k], hi_all[k]
        pts = np.empty((0, dims))
        if len(unc):
            vert = np.tile(lo, (corners.shape[0], 1))
            vert[:, unc] = lo[unc] + corners * (hi[unc] - lo[unc])
            vert = np.unique(vert, axis=0)  # degenerate cuts (a core) repeat vertices
            n_vert += vert.shape[0]
            pts = vert
        else:
            pts = lo[None, :]
            n_vert += 1
        pts = np.vstack([pts, lo + unit * (hi - lo)])
        lv.append(np.full(pts.shape[0], k, dtype=np.int64))
        vals.append(pts[:, :d])
        picks.append(pts[:, d:])
    return Design(levels, np.concatenate(lv), np.vstack(vals), np.vstack(picks), n_vert)


def envelope(x: np.ndarray, level: np.ndarray, k: int) -> np.ndarray:
    """The nested envelope ``(..., K, 2)`` of crisp samples ``x[..., s]`` whose levels are
    ``level[s]`` (ascending): cut k is the min and max over every sample of level >= k."""
    starts = np.searchsorted(level, np.arange(k))
    if np.any(np.diff(starts) <= 0) or starts[-1] >= level.shape[0]:
        raise InvalidInputError("every level needs at least one sample")
    lo = np.minimum.reduceat(x, starts, axis=-1)
    hi = np.maximum.reduceat(x, starts, axis=-1)
    lo = np.minimum.accumulate(lo[..., ::-1], axis=-1)[..., ::-1]
    hi = np.maximum.accumulate(hi[..., ::-1], axis=-1)[..., ::-1]
    return np.stack([lo, hi], axis=-1)
