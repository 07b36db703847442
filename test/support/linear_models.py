"""Linear test models with fuzzy parameters, for expectations known in closed form.

``decay``: ``y' = -k y`` (k may be fuzzy). ``oscillator``: ``x' = v``, ``v' = -w2 x`` (w2 may be
fuzzy). Both follow the packing convention of the package's models: the levels, then one
block of K cut pairs per fuzzy-capable parameter; in sample mode (the extension method) each
level is a crisp sample and its cut is the sample's value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo
from fuzzy_hdc_ros.models.params import FuzzyParams, Samples, Value, cut_blocks, param
from fuzzy_hdc_ros.models.signatures import RHS, no_post


@dataclass(frozen=True)
class DecayParams(FuzzyParams):
    k: Value = param(1.0, "1/s", "decay rate", 0.0, fuzzy=True)

    def pack(self, levels, dt, samples: Samples | None = None):
        r = levels if samples is None else samples.r
        return np.concatenate([r, cut_blocks(self, ("k",), levels, samples)])


@njit(RHS, cache=True)
def _decay_rhs(t, x, inputs, params, comp, out):
    kk = x.shape[1]
    for j in range(kk):
        k_lo = params[kk + 2 * j]
        k_hi = params[kk + 2 * j + 1]
        m_lo, m_hi = iv.mul(k_lo, k_hi, x[0, j, 0], x[0, j, 1])
        out[0, j, 0] = -m_hi
        out[0, j, 1] = -m_lo


DECAY = ModelSpec(
    "decay", (StateInfo("position", "1"),), ("u",), _decay_rhs, no_post, DecayParams, (0,),
    post_after=(),
)  # fmt: skip


@dataclass(frozen=True)
class OscillatorParams(FuzzyParams):
    w2: Value = param(4.0, "1/s^2", "stiffness over mass", 0.0, fuzzy=True)

    def pack(self, levels, dt, samples: Samples | None = None):
        r = levels if samples is None else samples.r
        return np.concatenate([r, cut_blocks(self, ("w2",), levels, samples)])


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


OSCILLATOR = ModelSpec(
    "oscillator", (StateInfo("position", "1"), StateInfo("velocity", "1/s")), ("u",),
    _oscillator_rhs, no_post, OscillatorParams, (1, 0), post_after=(),
)  # fmt: skip
