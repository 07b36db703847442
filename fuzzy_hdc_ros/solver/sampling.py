"""Deterministic samples of the alpha-cuts of uncertain inputs, and the envelope over them.

The attainable set of a fuzzy model at level r is the set of crisp trajectories whose
uncertain inputs (parameters, initial values, the disturbance spread, the picks of the fuzzy
signum) lie in their r-cuts. It is approximated from inside by finitely many crisp
trajectories. Per level, the design holds, in the unit coordinates of that level's cut box:

- the box's vertices (every uncertain dimension, signum picks included, at 0 or 1);
- points along the box's edges: ``edge_points`` = 2^L - 1 interior points ``q / 2^L`` on
  every edge along an input (not a pick), the other dimensions at a vertex, so with extreme
  signum picks: where the dense references find the extremes the vertices miss;
- ``n`` points of a scrambled Sobol set, the same unit points at every level;
- refinement points, added by :func:`neighbours` around the samples that hold a bound.

Every sample has a tier: 0 for the *half design* (the vertices, the edge points of the next
coarser edge grid, the first half of the Sobol points, the even refinement rounds), 1 for
the rest (the other edge points and Sobol points, the odd refinement rounds). The envelope's
growth from the half design to the whole one is the run's error estimate. A trajectory of
level k is attainable at every level below k too, so the envelope at level k is taken over
all samples of levels >= k: the cuts nest by construction.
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
#: largest number of edge points per edge (2^L - 1)
MAX_EDGE_POINTS = 15
VERTEX, EDGE, SOBOL, REFINED = 0, 1, 2, 3
KINDS = ("vertex", "edge", "sobol", "refined")


@dataclass(frozen=True)
class Design:
    """S crisp samples, ordered by level: ``level[s]`` (index into the K levels),
    ``unit[s]`` (coordinates in [0, 1] in the level's cut box: the d inputs, then the m
    picks), ``values[s, j]`` (input j's value), ``picks[s, m]``, ``tier[s]`` (0: in the half
    design) and ``kind[s]`` (:data:`KINDS`)."""

    levels: np.ndarray
    lo: np.ndarray  # (K, d + m) the cut boxes: lower corners
    hi: np.ndarray  # (K, d + m) upper corners
    n_inputs: int
    level: np.ndarray
    unit: np.ndarray
    tier: np.ndarray
    kind: np.ndarray

    @property
    def size(self) -> int:
        return int(self.level.shape[0])

    @property
    def values(self) -> np.ndarray:
        d = self.n_inputs
        lo, hi = self.lo[self.level, :d], self.hi[self.level, :d]
        return lo + self.unit[:, :d] * (hi - lo)

    @property
    def picks(self) -> np.ndarray:
        return self.unit[:, self.n_inputs :]

    def r(self) -> np.ndarray:
        """The alpha level of each sample (S,)."""
        return self.levels[self.level]

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))

    def uncertain(self, k: int) -> np.ndarray:
        """Indices of the dimensions whose cut at level k has a width (picks always)."""
        return np.flatnonzero(self.hi[k] > self.lo[k])

    def extended(self, level: np.ndarray, unit: np.ndarray, kind: int, tier: int) -> Design:
        """This design with samples of one ``kind`` and ``tier`` appended, re-sorted by level
        (stable: the existing samples keep their order and tiers)."""
        lv = np.concatenate([self.level, level.astype(np.int64)])
        order = np.argsort(lv, kind="stable")
        return Design(
            self.levels, self.lo, self.hi, self.n_inputs, lv[order],
            np.vstack([self.unit, unit])[order],
            np.concatenate([self.tier, np.full(len(level), tier, np.int8)])[order],
            np.concatenate([self.kind, np.full(len(level), kind, np.int8)])[order],
        )  # fmt: skip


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


def _edge_fractions(edge_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The fractions q / 2^L of ``edge_points = 2^L - 1`` and their tiers (q even: 0)."""
    if edge_points < 0 or edge_points > MAX_EDGE_POINTS or (edge_points + 1) & edge_points:
        raise InvalidInputError(
            f"edge points must be 0, 1, 3, 7 or 15 (2^L - 1, nested grids), got {edge_points}"
        )
    q = np.arange(1, edge_points + 1)
    return q / (edge_points + 1), (q % 2).astype(np.int8)


def design(
    trapezoids: Sequence[Sequence[float]],
    n_picks: int,
    levels: np.ndarray,
    n: int = 0,
    seed: int = 0,
    edge_points: int = 1,
) -> Design:
    """Samples for the K ``levels`` (module docstring): vertices, ``edge_points`` points on
    every edge along an input, ``n`` Sobol points per level."""
    if n < 0:
        raise InvalidInputError(f"the number of Sobol samples must be >= 0, got {n}")
    frac, frac_tier = _edge_fractions(edge_points)
    traps = [tuple(float(v) for v in t) for t in trapezoids]
    d = len(traps)
    dims = d + n_picks
    levels = np.asarray(levels, dtype=float)
    lo = np.zeros((len(levels), dims))
    hi = np.ones((len(levels), dims))
    for j, t in enumerate(traps):
        lo[:, j], hi[:, j] = cut_bounds(t, levels)
    n_unc = np.count_nonzero(hi[0] > lo[0])
    if n_unc > MAX_VERTEX_DIMS:
        raise InvalidInputError(
            f"{n_unc} uncertain dimensions: at most {MAX_VERTEX_DIMS} get all their box "
            "vertices; make some inputs crisp"
        )
    sobol = unit_points(dims, n, seed)
    sobol_tier = (np.arange(n) >= n // 2).astype(np.int8)
    parts: list[tuple[int, np.ndarray, np.ndarray, int]] = []  # (level, unit, tier, kind)
    for k in range(len(levels)):
        unc = np.flatnonzero(hi[k] > lo[k])
        corners = np.array(list(itertools.product((0.0, 1.0), repeat=len(unc))))
        vert = np.zeros((len(corners), dims))
        vert[:, unc] = corners.reshape(len(corners), len(unc))
        parts.append((k, vert, np.zeros(len(vert), np.int8), VERTEX))
        for j in (i for i in unc if i < d):  # edges along inputs; the others at vertices
            others = [i for i in unc if i != j]
            base = np.zeros((2 ** len(others), dims))
            base[:, others] = np.array(list(itertools.product((0.0, 1.0), repeat=len(others))))
            for f, tier in zip(frac, frac_tier, strict=True):
                pts = base.copy()
                pts[:, j] = f
                parts.append((k, pts, np.full(len(pts), tier, np.int8), EDGE))
        if n:
            parts.append((k, _project(sobol, unc), sobol_tier, SOBOL))
    return Design(
        levels, lo, hi, d,
        np.concatenate([np.full(len(u), k, np.int64) for k, u, _, _ in parts]),
        np.vstack([u for _, u, _, _ in parts]),
        np.concatenate([t for _, _, t, _ in parts]),
        np.concatenate([np.full(len(u), kind, np.int8) for _, u, _, kind in parts]),
    )  # fmt: skip


def _project(unit: np.ndarray, unc: np.ndarray) -> np.ndarray:
    """Unit points with the dimensions that have no width at this level set to 0 (they map
    to the cut's one value either way; 0 keeps the coordinates comparable)."""
    out = np.zeros_like(unit)
    out[:, unc] = unit[:, unc]
    return out


def neighbours(
    des: Design, holders: np.ndarray, step: float, limit: int
) -> tuple[np.ndarray, np.ndarray]:
    """Refinement candidates: for each holder sample, the points ``step`` away along each of
    its level's uncertain dimensions (both ways, clipped to the box): moves along the box's
    edges and faces from a vertex or an edge point. Points the design has already are left
    out; at most ``limit`` candidates, the holders taken in turn from every level (so that
    a small budget refines all levels alike). Returns (level, unit)."""
    order = np.array(_by_level_in_turn(des, np.asarray(holders, dtype=np.int64)), np.int64)
    dims = des.unit.shape[1]
    if not len(order) or not dims:
        return np.zeros(0, np.int64), np.zeros((0, dims))
    # every holder x dimension x sign, in that order; the moved coordinate clipped to the box
    pts = np.repeat(des.unit[order][:, None, None, :], 2, axis=2).repeat(dims, axis=1)
    j = np.arange(dims)
    moved = des.unit[order][:, :, None] + np.array([-step, step])
    pts[:, j, :, j] = np.clip(moved, 0.0, 1.0).transpose(1, 0, 2)
    lv = np.repeat(des.level[order], 2 * dims)
    valid = np.repeat((des.hi > des.lo)[des.level[order]], 2, axis=1).ravel()
    pts, lv = pts.reshape(-1, dims)[valid], lv[valid]
    # the first of equal points (rounded), after the design's own: kept
    keys = np.column_stack([np.concatenate([des.level, lv]).astype(float),
                            _key(np.vstack([des.unit, pts]))])  # fmt: skip
    rows = np.ascontiguousarray(keys).view(np.dtype((np.void, keys.itemsize * keys.shape[1])))
    _, first = np.unique(rows.ravel(), return_index=True)
    new = np.zeros(len(keys), bool)
    new[first] = True
    keep = np.flatnonzero(new[des.size :])[: int(limit)]
    return lv[keep].astype(np.int64), pts[keep]


def _by_level_in_turn(des: Design, holders: np.ndarray) -> list[int]:
    """The holders reordered: the first of each level, then the second of each, ..."""
    groups = [list(holders[des.level[holders] == k]) for k in np.unique(des.level[holders])]
    return [int(s) for turn in itertools.zip_longest(*groups) for s in turn if s is not None]


def _key(unit: np.ndarray) -> np.ndarray:
    """Unit coordinates rounded for comparison (1e-12)."""
    return np.round(unit, 12) + 0.0  # + 0.0: -0.0 and 0.0 compare equal as bytes


def nest(lo_hi: np.ndarray) -> np.ndarray:
    """Envelope per own level ``(..., K, 2)`` -> nested cuts: level k over levels >= k."""
    lo = np.minimum.accumulate(lo_hi[..., ::-1, 0], axis=-1)[..., ::-1]
    hi = np.maximum.accumulate(lo_hi[..., ::-1, 1], axis=-1)[..., ::-1]
    return np.stack([lo, hi], axis=-1)


def envelope(x: np.ndarray, level: np.ndarray, k: int) -> np.ndarray:
    """The nested envelope ``(..., K, 2)`` of crisp samples ``x[..., s]`` whose levels are
    ``level[s]``: cut k is the min and max over every sample of level >= k (a level without
    samples of its own takes the cut above it; above the highest sampled level: +-inf)."""
    own = np.empty((*x.shape[:-1], k, 2))
    own[..., 0], own[..., 1] = np.inf, -np.inf
    for j in np.unique(level):
        sel = x[..., level == j]
        own[..., j, 0] = sel.min(axis=-1)
        own[..., j, 1] = sel.max(axis=-1)
    return nest(own)
