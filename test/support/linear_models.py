"""Linear test models with fuzzy parameters, for expectations known in closed form.

``decay``: ``y' = -k y`` (k may be fuzzy). ``oscillator``: ``x' = v``, ``v' = -w2 x`` (w2 may be
fuzzy). Both follow the packing convention of the package's models (the levels, then one
block of K cut pairs per fuzzy-capable parameter) and have a crisp right-hand side for the
attainable set (``models.crisp.CrispModel``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo
from fuzzy_hdc_ros.models.crisp import CrispModel, no_bound, no_constraint, rows_from
from fuzzy_hdc_ros.models.params import FuzzyParams, Value, cut_blocks, param
from fuzzy_hdc_ros.models.signatures import RHS, no_post


@dataclass(frozen=True)
class DecayParams(FuzzyParams):
    k: Value = param(1.0, "1/s", "decay rate", 0.0, fuzzy=True)

    def pack(self, levels, dt):
        return np.concatenate([levels, cut_blocks(self, ("k",), levels)])


@njit(RHS, cache=True)
def _decay_rhs(t, x, inputs, params, comp, out):
    kk = x.shape[1]
    for j in range(kk):
        k_lo = params[kk + 2 * j]
        k_hi = params[kk + 2 * j + 1]
        m_lo, m_hi = iv.mul(k_lo, k_hi, x[0, j, 0], x[0, j, 1])
        out[0, j, 0] = -m_hi
        out[0, j, 1] = -m_lo


@njit(inline="always", error_model="numpy")
def _decay_rates(x, p, c, u, dt, a, b, f, jac, work):
    for s in range(a, b):
        f[0, s - a] = -p[0, s] * x[0, s]
        jac[0, s - a] = -p[0, s]


@njit(inline="always", error_model="numpy")
def _nothing(x, p, c, u, a, b, f, jac, work):
    return


def _pack_rows(names):
    def pack(params, values, r, picks, dt):
        rows = rows_from(params, names, values, len(r))
        return np.stack([rows[n] for n in names]), np.zeros(1)

    return pack


#: y' = -k y as one crisp drift (no kick group)
DECAY_CRISP = CrispModel(
    ("k",), (), (0,), _nothing, _decay_rates, no_bound, no_constraint, _pack_rows(("k",)),
    n_work=0, default_dt=1e-3,
)  # fmt: skip

DECAY = ModelSpec(
    "decay", (StateInfo("position", "1"),), ("u",), _decay_rhs, no_post, DecayParams, (0,),
    post_after=(), crisp=DECAY_CRISP,
)  # fmt: skip


@dataclass(frozen=True)
class OscillatorParams(FuzzyParams):
    w2: Value = param(4.0, "1/s^2", "stiffness over mass", 0.0, fuzzy=True)

    def pack(self, levels, dt):
        return np.concatenate([levels, cut_blocks(self, ("w2",), levels)])


@njit(RHS, cache=True)
def _oscillator_rhs(t, x, inputs, params, comp, out):
    kk = x.shape[1]
    for j in range(kk):
        if comp != 1:
            out[0, j, 0] = x[1, j, 0]
            out[0, j, 1] = x[1, j, 1]
        if comp != 0:
            w_lo = params[kk + 2 * j]
            w_hi = params[kk + 2 * j + 1]
            m_lo, m_hi = iv.mul(w_lo, w_hi, x[0, j, 0], x[0, j, 1])
            out[1, j, 0] = -m_hi
            out[1, j, 1] = -m_lo


@njit(inline="always", error_model="numpy")
def _oscillator_accel(x, p, c, u, a, b, f, jac, work):
    for s in range(a, b):
        f[1, s - a] = -p[0, s] * x[0, s]
        jac[1, s - a] = 0.0


@njit(inline="always", error_model="numpy")
def _oscillator_rates(x, p, c, u, dt, a, b, f, jac, work):
    for s in range(a, b):
        f[0, s - a] = x[1, s]
        jac[0, s - a] = 0.0


#: x' = v (drift), v' = -w2 x (kick)
OSCILLATOR_CRISP = CrispModel(
    ("w2",), (1,), (0,), _oscillator_accel, _oscillator_rates, no_bound, no_constraint,
    _pack_rows(("w2",)), n_work=0, plain=(0, 1), default_dt=1e-3,
)  # fmt: skip

OSCILLATOR = ModelSpec(
    "oscillator", (StateInfo("position", "1"), StateInfo("velocity", "1/s")), ("u",),
    _oscillator_rhs, no_post, OscillatorParams, (1, 0), post_after=(), crisp=OSCILLATOR_CRISP,
)  # fmt: skip
