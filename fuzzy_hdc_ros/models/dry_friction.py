"""Dry friction, the seed paper's equation (2): ``y'' + a y' + mu Sgn(y') + y = u(t)``.

As a system: ``y' = v``, ``v' = u + d - a v - mu Sgn(v) - y`` with the fuzzy signum of
equation (1) evaluated at the core midpoint of v, and ``d`` an unknown constant input offset
(``disturbance_spread``, a fuzzy number of offsets, 0 by default). ``a``, ``mu`` and ``d`` may
be fuzzy; every operation is level-wise interval arithmetic. Defaults are the paper's
Section 4 values.

Packed parameters (:meth:`DryFrictionParams.pack`): ``[eps, delta]``, the K levels, the cut
blocks of ``a``, ``mu``, ``d`` (K pairs each), and a flag: 1 when ``a`` and ``mu`` are one
number each and ``d`` is 0 at every level (the paper's model: the rhs then takes its shorter
level loops, bit for bit the same). The crisp right-hand side of the same equation, for the
attainable set's samples, is :mod:`.dry_friction_crisp`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.fuzzy.signum import check_signum, sgn_coeffs
from fuzzy_hdc_ros.models import dry_friction_crisp
from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo
from fuzzy_hdc_ros.models.params import FuzzyParams, Value, cut_blocks, param
from fuzzy_hdc_ros.models.signatures import RHS, no_post, pairs
from fuzzy_hdc_ros.models.step_limits import EXTENSION, StepLimit, damping_dt, oscillator_dt

_EPS, _DELTA, _LEVELS = 0, 1, 2
#: the fuzzy-capable parameters, in the order of their cut blocks
CUT_NAMES = ("a", "mu", "disturbance_spread")
_A, _MU, _D = range(3)

#: doubles per level before the crisp flag: the level itself and one cut pair per block
_PER_LEVEL = 1 + 2 * len(CUT_NAMES)


@njit(cache=True, inline="always")
def _flag_index(k):
    """Where the packed vector holds the crisp flag: after the K levels and the cut blocks
    (an unsigned index, as :func:`_cut`'s)."""
    return np.uint64(_LEVELS + _PER_LEVEL * k)


@dataclass(frozen=True)
class DryFrictionParams(FuzzyParams):
    """The paper's Section 4 values; eps = 0 gives the crisp sign (the conclusions' test)."""

    a: Value = param(1.0, "1/s", "viscous damping coefficient a", 0.0, fuzzy=True)
    mu: Value = param(0.4, "m/s^2", "dry friction level mu", 0.0, fuzzy=True)
    eps: float = param(1e-4, "m/s", "fuzzy signum: half-width of the transition in v", 0.0)
    delta: float = param(0.6, "1", "fuzzy signum: core shrink factor delta", 0.0, 1.0)
    disturbance_spread: Value = param(
        0.0, "m/s^2", "unknown constant input offset d added to u (a fuzzy number)", fuzzy=True
    )

    def _check(self) -> None:
        check_signum(self.eps, self.delta, allow_crisp=True)

    def pack(self, levels: np.ndarray, dt: float) -> np.ndarray:
        """The kernel's vector (layout: module docstring; nothing depends on dt)."""
        levels = np.asarray(levels, dtype=float)
        head = [self.eps, self.delta]
        cuts = cut_blocks(self, CUT_NAMES, levels)
        a, mu, d = cuts.reshape(len(CUT_NAMES), len(levels), 2)
        crisp = bool(np.all(a == a[0, 0]) and np.all(mu == mu[0, 0]) and np.all(d == 0))
        out = np.concatenate([head, levels, cuts, [float(crisp)]]).astype(float)
        assert out.size == _LEVELS + _PER_LEVEL * len(levels) + 1  # the flag last
        return out


@njit(cache=True, inline="always")
def _cut(params, block, j, k):
    """The (lo, hi) cut of fuzzy-capable parameter ``block`` at level j (an unsigned index:
    no negative-index wrap-around per read)."""
    i = np.uint64(_LEVELS + k + 2 * (block * k + j))
    return params[i], params[i + np.uint64(1)]


@njit(RHS, cache=True, inline="always")
def rhs(t, x, inputs, params, comp, out):
    """y' = v; v' = u + d - a v - mu Sgn(v) - y, level-wise with x - y = x + (-1) y.

    Written with scalar indexing only (no array views): views cost reference-count
    atomics per step in a kernel that runs millions of steps per second. The guard on the
    last axis never returns (:data:`~.signatures.STATE`); it tells the compiler that the
    cut pairs are 16 bytes apart, which lets it vectorize the level loops.
    """
    if not pairs(x, out):
        return
    k = x.shape[1]
    if comp != 1:
        for j in range(k):
            out[0, j, 0] = x[1, j, 0]
            out[0, j, 1] = x[1, j, 1]
    if comp != 0:
        eps, delta = params[_EPS], params[_DELTA]
        u = inputs[0]
        vbar = 0.5 * (x[1, k - 1, 0] + x[1, k - 1, 1])
        # Sgn(v) at level r: (s_a + w, s_c - w), w = delta r s_b (fuzzy/signum.py)
        s_a, s_b, s_c = sgn_coeffs(vbar, eps)
        if params[_flag_index(k)] != 0.0:  # one a and one mu, d = 0
            a, _ = _cut(params, _A, 0, k)
            mu, _ = _cut(params, _MU, 0, k)
            if s_b == 0.0:  # a crisp Sgn (w = 0): u - mu Sgn is the same at every level
                ms_lo, ms_hi = iv.mul_crisp(mu, s_a, s_c)
                c_lo, c_hi = u - ms_hi, u - ms_lo
                for j in range(k):
                    av_lo, av_hi = iv.mul_crisp(a, x[1, j, 0], x[1, j, 1])
                    out[1, j, 0] = c_lo - av_hi - x[0, j, 1]
                    out[1, j, 1] = c_hi - av_lo - x[0, j, 0]
                return
            for j in range(k):
                w = delta * params[np.uint64(_LEVELS + j)] * s_b
                ms_lo, ms_hi = iv.mul_crisp(mu, s_a + w, s_c - w)
                av_lo, av_hi = iv.mul_crisp(a, x[1, j, 0], x[1, j, 1])
                out[1, j, 0] = u - ms_hi - av_hi - x[0, j, 1]
                out[1, j, 1] = u - ms_lo - av_lo - x[0, j, 0]
            return
        for j in range(k):
            w = delta * params[np.uint64(_LEVELS + j)] * s_b
            s_lo = s_a + w
            s_hi = s_c - w
            a_lo, a_hi = _cut(params, _A, j, k)
            mu_lo, mu_hi = _cut(params, _MU, j, k)
            d_lo, d_hi = _cut(params, _D, j, k)
            ms_lo, ms_hi = iv.mul(mu_lo, mu_hi, s_lo, s_hi)
            av_lo, av_hi = iv.mul(a_lo, a_hi, x[1, j, 0], x[1, j, 1])
            # u + d: skipped when d is exactly 0 (the paper's model, bit for bit)
            ud_lo = u if d_lo == 0.0 else u + d_lo
            ud_hi = u if d_hi == 0.0 else u + d_hi
            # -a v, -mu S and -y swap their endpoints (x - y = x + (-1) y)
            out[1, j, 0] = ud_lo - ms_hi - av_hi - x[0, j, 1]
            out[1, j, 1] = ud_hi - ms_lo - av_lo - x[0, j, 0]


def step_limits(p: DryFrictionParams, method: str) -> list[StepLimit]:
    """The oscillator ``y'' + a y' + y`` (w = 1) damped by ``a``, and for the gH methods the
    widths' damping limit ``dt a < 1`` (:mod:`.step_limits`; the friction transition is no
    limit of the runs, as for the cylinder: :mod:`.hdc_limits`)."""
    a_lo, a_hi = p.support("a")
    out = [
        StepLimit(
            "oscillation",
            f"{method} limit of y'' + a y' + y = 0",
            oscillator_dt(method, 1.0, a_lo),
            {"a": a_lo},
        )
    ]
    if method != EXTENSION:
        out.append(
            StepLimit("viscous damping", "gH widths: dt a < 1", damping_dt(a_hi), {"a": a_hi})
        )
    return out


MODEL = ModelSpec(
    name="dry_friction",
    states=(StateInfo("position", "m"), StateInfo("velocity", "m/s")),
    inputs=("u",),
    rhs=rhs,
    post=no_post,
    params_type=DryFrictionParams,
    update_order=(1, 0),
    post_after=(),  # no constraints: the semi-implicit kernel never calls post
    default_floors={"position": 0.05, "velocity": 0.05},
    default_v_small=0.05,
    default_choice="friction",
    default_dt=1e-5,
    picks=("friction_sign",),
    crisp=dry_friction_crisp.CRISP,
    step_limits=step_limits,
)


def default_initial(params: DryFrictionParams) -> dict[str, float]:
    """The paper's crisp initial values y(0) = 0, v(0) = 1."""
    return {"position": 0.0, "velocity": 1.0}
