"""The cylinder's interval right-hand side as it was before the branch-free rewrite
(``fuzzy_hdc_ros/models/hdc.py`` at commit 5ccf139), frozen: the reference that
``test/unit/test_hdc_rhs_rewrite.py`` compares the model's ``rhs`` with bit for bit.

It reads the same packed parameter layout (the model's ``_cut``, ``_ends``, ``_level`` and
index constants) and the package's interval and signum helpers with their per-level
branches (``iv.mul``, ``iv.div_pos``, ``iv.exp_neg``, ``iv.signed_sqrt``, ``sgn_cut``).
"""

from __future__ import annotations

from numba import njit

from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.fuzzy.signum import sgn_cut
from fuzzy_hdc_ros.models.hdc import (
    _AA,
    _AB,
    _ALPHA,
    _CI,
    _CV,
    _DELTA,
    _DPLIN,
    _E,
    _EPS,
    _FC,
    _FD,
    _FS,
    _G,
    _H,
    _IM,
    _INV_SQRT_DP,
    _LEAKY,
    _MU,
    _P0,
    _PT,
    _VEPS,
    _VP,
    PA,
    PB,
    V,
    Y,
    _cut,
    _ends,
    _level,
)
from fuzzy_hdc_ros.models.signatures import RHS


@njit(cache=True, inline="always")
def _valve_flow(plo, phi, u, sgn_lo, sgn_hi, crisp, j, k, params):
    """Cut of ``G a(p, u) u`` for the crisp (saturated) voltage u: interval arithmetic.

    ``crisp`` is Sgn(u) when it is crisp (+1 or -1), 0 when it is fuzzy (|u| < valve_eps);
    then ``[sgn_lo, sgn_hi]`` is its cut at this level.
    """
    p0_lo, p0_hi = _cut(params, _P0, j, k)
    pt_lo, pt_hi = _cut(params, _PT, j, k)
    if crisp > 0:  # (p0 + pt - 2p)/2 + (p0 - pt)/2 = p0 - p, decreasing in p
        x_lo, x_hi = p0_lo - phi, p0_hi - plo
    elif crisp < 0:  # -(p0 + pt - 2p)/2 + (p0 - pt)/2 = p - pt
        x_lo, x_hi = plo - pt_hi, phi - pt_lo
    else:
        mid_lo = 0.5 * (p0_lo + pt_lo)
        mid_hi = 0.5 * (p0_hi + pt_hi)
        x_lo, x_hi = iv.mul(mid_lo - phi, mid_hi - plo, sgn_lo, sgn_hi)
        x_lo += 0.5 * (p0_lo - pt_hi)
        x_hi += 0.5 * (p0_hi - pt_lo)
    dp, inv_sqrt_dp = params[_DPLIN], params[_INV_SQRT_DP]
    a_lo = iv.signed_sqrt(x_lo, dp, inv_sqrt_dp)
    a_hi = a_lo if x_hi == x_lo else iv.signed_sqrt(x_hi, dp, inv_sqrt_dp)
    g_lo, g_hi = _cut(params, _G, j, k)
    c_lo, c_hi = iv.scale(u, g_lo, g_hi)  # G u, G >= 0
    return iv.mul(c_lo, c_hi, a_lo, a_hi)


@njit(cache=True, inline="always")
def _crisp_sign(v, eps):
    """Sgn_{eps}(v) when it is crisp (+1 or -1, the order of sgn_cut), else 0."""
    if v <= -eps:
        return -1
    if v >= eps:
        return 1
    return 0


@njit(cache=True, inline="always")
def _rhs_levels(t, x, inputs, params, comp, out):
    """The body of :func:`rhs`."""
    k = x.shape[1]
    if comp < 0 or comp == Y:
        for j in range(k):
            out[Y, j, 0], out[Y, j, 1] = _ends(x, V, j)
    delta = params[_DELTA]
    if comp < 0 or comp == V:
        eps = params[_EPS]
        fd = inputs[1]
        vbar = 0.5 * (x[V, k - 1, 0] + x[V, k - 1, 1])
        sv = _crisp_sign(vbar, eps)
        # the Stribeck factor exp(-|v| / alpha) first, into out[V]: the loop below then has
        # no function call (around which every live float would be spilled)
        for j in range(k):
            vlo, vhi = _ends(x, V, j)
            m_lo, m_hi = iv.iabs(vlo, vhi)
            al_lo, al_hi = _cut(params, _ALPHA, j, k)
            out[V, j, 0], out[V, j, 1] = iv.exp_neg(m_lo, m_hi, al_lo, al_hi)
        for j in range(k):
            vlo, vhi = _ends(x, V, j)
            e_lo, e_hi = _ends(out, V, j)
            fc_lo, fc_hi = _cut(params, _FC, j, k)
            fs_lo, fs_hi = _cut(params, _FS, j, k)
            g_lo = fc_lo + fs_lo * e_lo  # F_c, F_s >= 0 and 0 < e <= 1
            g_hi = fc_hi + fs_hi * e_hi
            if sv > 0:
                f_lo, f_hi = g_lo, g_hi
            elif sv < 0:
                f_lo, f_hi = -g_hi, -g_lo
            else:
                s_lo, s_hi = sgn_cut(vbar, eps, delta, _level(params, j))
                f_lo, f_hi = iv.mul(s_lo, s_hi, g_lo, g_hi)
            # F_f = mu v + Sgn(v) (F_c + F_s e); hydraulic force A_A pA - A_B pB
            mu_lo, mu_hi = _cut(params, _MU, j, k)
            mv_lo, mv_hi = iv.mul(mu_lo, mu_hi, vlo, vhi)
            ff_lo = mv_lo + f_lo
            ff_hi = mv_hi + f_hi
            aa_lo, aa_hi = _cut(params, _AA, j, k)
            ab_lo, ab_hi = _cut(params, _AB, j, k)
            pa_lo, pa_hi = _ends(x, PA, j)
            pb_lo, pb_hi = _ends(x, PB, j)
            fh_lo = aa_lo * pa_lo - ab_hi * pb_hi  # areas and pressures >= 0
            fh_hi = aa_hi * pa_hi - ab_lo * pb_lo
            d_lo, d_hi = _cut(params, _FD, j, k)
            # F_d plus the fuzzy spread; skipped when exactly 0 (bit for bit the crisp load)
            fd_lo = fd if d_lo == 0.0 else fd + d_lo
            fd_hi = fd if d_hi == 0.0 else fd + d_hi
            im_lo, im_hi = _cut(params, _IM, j, k)
            out[V, j, 0], out[V, j, 1] = iv.mul(
                fh_lo - ff_hi - fd_hi, fh_hi - ff_lo - fd_lo, im_lo, im_hi
            )
    if comp < 0 or comp >= PA:
        u = min(max(inputs[0], -1.0), 1.0)
        h, ueps = params[_H], params[_VEPS]
        leaky = params[_LEAKY] != 0.0  # the leak-free model skips those terms
        l_lo = l_hi = 0.0
        su = _crisp_sign(u, ueps)
        for j in range(k):
            r = _level(params, j)
            sg_lo = sg_hi = 0.0
            if su == 0:
                sg_lo, sg_hi = sgn_cut(u, ueps, delta, r)
            vlo, vhi = _ends(x, V, j)
            y_lo, y_hi = _ends(x, Y, j)
            # volumes at y clamped to the stroke: always >= V_pipe > 0
            ylo = min(max(y_lo, 0.0), h)
            yhi = min(max(y_hi, 0.0), h)
            palo, pahi = _ends(x, PA, j)
            pblo, pbhi = _ends(x, PB, j)
            e_lo, e_hi = _cut(params, _E, j, k)
            vp_lo, vp_hi = _cut(params, _VP, j, k)
            if leaky:
                cv_lo, cv_hi = _cut(params, _CV, j, k)
                ci_lo, ci_hi = _cut(params, _CI, j, k)
                p0_lo, p0_hi = _cut(params, _P0, j, k)
                pt_lo, pt_hi = _cut(params, _PT, j, k)
                ps_lo, ps_hi = p0_lo + pt_lo, p0_hi + pt_hi
                # C_i (pA - pB), the internal leak from A to B
                i_lo, i_hi = iv.mul(ci_lo, ci_hi, palo - pbhi, pahi - pblo)
            if comp < 0 or comp == PA:
                aa_lo, aa_hi = _cut(params, _AA, j, k)
                q_lo, q_hi = _valve_flow(palo, pahi, u, sg_lo, sg_hi, su, j, k, params)
                if leaky:  # into A: C_v (p0 + pt - 2 pA) - C_i (pA - pB)
                    c_lo, c_hi = iv.mul(cv_lo, cv_hi, ps_lo - 2.0 * pahi, ps_hi - 2.0 * palo)
                    l_lo = c_lo - i_hi
                    l_hi = c_hi - i_lo
                av_lo, av_hi = iv.mul(aa_lo, aa_hi, vlo, vhi)
                d_lo, d_hi = iv.div_pos(
                    q_lo + l_lo - av_hi,
                    q_hi + l_hi - av_lo,
                    vp_lo + aa_lo * ylo,
                    vp_hi + aa_hi * yhi,
                )
                out[PA, j, 0], out[PA, j, 1] = iv.mul(e_lo, e_hi, d_lo, d_hi)
            if comp < 0 or comp == PB:
                ab_lo, ab_hi = _cut(params, _AB, j, k)
                q_lo, q_hi = _valve_flow(pblo, pbhi, -u, -sg_hi, -sg_lo, -su, j, k, params)
                # flow into B: A_B v + G a(pB, -U) (-U) + C_v (p0 + pt - 2 pB) + C_i (pA - pB)
                if leaky:
                    c_lo, c_hi = iv.mul(cv_lo, cv_hi, ps_lo - 2.0 * pbhi, ps_hi - 2.0 * pblo)
                    l_lo = c_lo + i_lo
                    l_hi = c_hi + i_hi
                bv_lo, bv_hi = iv.mul(ab_lo, ab_hi, vlo, vhi)
                d_lo, d_hi = iv.div_pos(
                    bv_lo + q_lo + l_lo,
                    bv_hi + q_hi + l_hi,
                    vp_lo + ab_lo * (h - yhi),
                    vp_hi + ab_hi * (h - ylo),
                )
                out[PB, j, 0], out[PB, j, 1] = iv.mul(e_lo, e_hi, d_lo, d_hi)


@njit(RHS, cache=True, error_model="numpy")
def rhs_before(t, x, inputs, params, comp, out):
    """Level-wise right-hand side of the cylinder (all components if comp < 0).

    Every parameter is its cut at the level (crisp: a degenerate cut). Scalar indexing
    only: no array views or temporaries (reference-count atomics per step).
    """
    _rhs_levels(t, x, inputs, params, comp, out)
