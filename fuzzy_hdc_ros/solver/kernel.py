"""The compiled fuzzy Euler kernel: one step loop for every model, rule and integrator,
compiled once per model (its hooks called directly) and cached.

Per step and per state component i, with increment ``g = h f(t, x)``:
branch (i) ``x_i + g_i`` or branch (ii) ``(x_i- + g_i+, x_i+ + g_i-)``, the latter only when it
is a valid fuzzy number (exact check, every level). The choice function picks; a pick of (ii)
that does not exist falls back to (i) and is counted.

Methods: ``EXPLICIT`` evaluates f once at the start of the step (the paper's Euler) and
applies the model's constraints (``post`` with comp = -1) after all components;
``SEMI_IMPLICIT`` updates the components one at a time in ``order``, each with f evaluated
on the already updated and constrained ones (``post`` with comp = i right after each
component i with ``post_mask[i]``): symplectic Euler for velocity-then-position/pressure
orderings.

The kernel's own level loops (the increments ``g = h f``, the existence of branch (ii),
the branches) have two forms, chosen per model (``_FLAT``). For a model whose rhs is inlined
into the kernel (``inline="always"``: dry friction) they run on flat views of the
``(n, K, 2)`` arrays with unsigned indices (no negative-index wrap-around), which the
compiler vectorizes; each built-in rule's increment is made right before its choice (a
built-in rule reads its own component's only), and whether (ii) exists is checked only when
(ii) is picked (the built-in rules ignore that argument). For an rhs called as a function
(the cylinder's: inlined, it compiles for minutes) they are scalar code on the ``(n, K, 2)``
arrays, the existence of (ii) checked in the pass that makes the increment (vector loads
right after the call's scalar stores would wait for them). A user rule may read every
increment and gets whether (ii) exists: both are made before its first choice.

Before the rhs of each step, the model's ``input_dynamics`` hook turns the step's raw
inputs into the ones the rhs sees and advances the crisp auxiliary state ``aux`` (not
called when ``aux`` is empty: models without auxiliary dynamics, or with them off).

:func:`kernel_for` gives the kernel of one model: a copy of :func:`_integrate` whose hooks
(``_rhs``, ``_post``, ``_input_dynamics``, and a user rule's ``_choose``) are the model's
compiled functions, so that they are called directly (no first-class function values: a
call costs no typing of function arguments, and LLVM sees the callee). Each copy is cached
by numba under a name that carries a hash of the sources it is compiled from (this module's
and the hooks' files), so an edited model never loads a stale kernel. The arguments are two
structrefs (:mod:`.problem`) and two numbers.
"""

from __future__ import annotations

import math
import types as pytypes
from typing import Any

import numpy as np
from numba import config, njit, types

from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver import kernel_names as names
from fuzzy_hdc_ros.solver.choice import LINEAR_WIDTH, USER, builtin_choose
from fuzzy_hdc_ros.solver.numba_internals import borrowed
from fuzzy_hdc_ros.solver.problem import DRIVE, PROBLEM
from fuzzy_hdc_ros.solver.signals import value

EXPLICIT, SEMI_IMPLICIT = 0, 1
#: what replaces a chosen branch (ii) that does not exist: the paper's branch (i), or the
#: g-difference x ⊖_g (-1) g (Bede and Stefanini 2013; the nested hull, over the levels
#: beta >= r, of the level-wise gH differences), which always exists
FALLBACK_I, FALLBACK_G = 0, 1
BRANCH_I, BRANCH_II, BRANCH_G = 0, 1, 2
OK, DIVERGED = 0, 1
#: unsigned index constants: uint64 indices skip numba's negative-index wrap-around
_U0, _U1, _U2 = np.uint64(0), np.uint64(1), np.uint64(2)

#: counts columns: branch (i) taken, branch (ii) taken, (ii) chosen but not existing
COUNT_I, COUNT_II, COUNT_FALLBACK = 0, 1, 2

#: (status, steps done, first non-finite component) (problem, drive, t0, n_steps)
SIGNATURE = types.UniTuple(types.int64, 3)(PROBLEM, DRIVE, types.float64, types.int64)


@njit(cache=True, inline="always")
def _apply_g(xf, gf, base, kk):
    """Write the g-difference x_i ⊖_g (-1) g_i, from the core outwards; False if non-finite."""
    lo_in = math.inf
    hi_in = -math.inf
    for m in range(kk):
        j = base + _U2 * (kk - _U1 - m)
        a = xf[j] + gf[j + _U1]
        b = xf[j + _U1] + gf[j]
        lo_in = min(lo_in, min(a, b))
        hi_in = max(hi_in, max(a, b))
        xf[j] = lo_in
        xf[j + _U1] = hi_in
    return math.isfinite(lo_in) and math.isfinite(hi_in)


@njit(cache=True, inline="always")
def _apply(xf, gf, base, kk, branch):
    """Write branch 0 or 1 of the component at ``base`` into x; returns False on a
    non-finite result (checked without a branch per value)."""
    if branch == BRANCH_G:
        return _apply_g(xf, gf, base, kk)
    ok = True
    if branch == BRANCH_I:
        for j in range(base, base + _U2 * kk):
            v = xf[j] + gf[j]
            xf[j] = v
            ok &= math.isfinite(v)
    else:
        for m in range(kk):
            j = base + _U2 * m
            lo = xf[j] + gf[j + _U1]
            hi = xf[j + _U1] + gf[j]
            xf[j] = lo
            xf[j + _U1] = hi
            ok &= math.isfinite(lo) & math.isfinite(hi)
    return ok


@njit(cache=True, inline="always")
def _apply_g_cuts(x, g, i):
    """Write the g-difference x_i ⊖_g (-1) g_i, from the core outwards; False if non-finite."""
    kk = x.shape[1]
    lo_in = math.inf
    hi_in = -math.inf
    for k in range(kk - 1, -1, -1):
        a = x[i, k, 0] + g[i, k, 1]
        b = x[i, k, 1] + g[i, k, 0]
        lo_in = min(lo_in, min(a, b))
        hi_in = max(hi_in, max(a, b))
        x[i, k, 0] = lo_in
        x[i, k, 1] = hi_in
    return math.isfinite(lo_in) and math.isfinite(hi_in)


@njit(cache=True, inline="always")
def _apply_cuts(x, g, i, branch):
    """:func:`_apply` on the (n, K, 2) arrays (scalar code: see _FLAT)."""
    if branch == BRANCH_G:
        return _apply_g_cuts(x, g, i)
    ok = True
    if branch == BRANCH_I:
        for k in range(x.shape[1]):
            lo = x[i, k, 0] + g[i, k, 0]
            hi = x[i, k, 1] + g[i, k, 1]
            x[i, k, 0] = lo
            x[i, k, 1] = hi
            ok &= math.isfinite(lo) & math.isfinite(hi)
    else:
        for k in range(x.shape[1]):
            lo = x[i, k, 0] + g[i, k, 1]
            hi = x[i, k, 1] + g[i, k, 0]
            x[i, k, 0] = lo
            x[i, k, 1] = hi
            ok &= math.isfinite(lo) & math.isfinite(hi)
    return ok


@njit(cache=True, inline="always")
def _copy_flat(src, dst):
    for j in range(src.shape[0]):
        dst[j] = src[j]


@njit(cache=True, inline="always")
def _scale(ff, lo, hi, h):
    """The increments ``g = h f``, in place of f, over the flat range [lo, hi)."""
    for j in range(lo, hi):
        ff[j] = ff[j] * h


@njit(cache=True, inline="always")
def _ii_exists(xf, gf, base, kk):
    """Whether branch (ii) of the component at ``base`` is a fuzzy number: ordered and
    nested cuts. One pass over the levels without a branch or an early exit; each cut is
    compared with its recomputed neighbour (no value carried from level to level)."""
    bad = xf[base] + gf[base + _U1] > xf[base + _U1] + gf[base]
    for m in range(_U1, kk):
        j = base + _U2 * m
        lo = xf[j] + gf[j + _U1]
        hi = xf[j + _U1] + gf[j]
        bad |= (lo > hi) | (lo < xf[j - _U2] + gf[j - _U1]) | (hi > xf[j - _U1] + gf[j - _U2])
    return not bad


@njit(cache=True, inline="always")
def _scale_check(f, x, i, h):
    """The increment ``g_i = h f_i``, in place of f_i, and whether branch (ii) of component
    i exists (:func:`_ii_exists`) in the same pass, on the (n, K, 2) arrays (scalar code:
    see _FLAT)."""
    kk = x.shape[1]
    plo = -math.inf
    phi = math.inf
    bad = False
    for k in range(kk):
        g_lo = f[i, k, 0] * h
        g_hi = f[i, k, 1] * h
        f[i, k, 0] = g_lo
        f[i, k, 1] = g_hi
        lo = x[i, k, 0] + g_hi
        hi = x[i, k, 1] + g_lo
        bad |= (lo > hi) | (lo < plo) | (hi > phi)
        plo = lo
        phi = hi
    return not bad


# the hooks of one model: globals of each compiled copy of _integrate (see kernel_for)
_rhs: Any = None
_post: Any = None
_input_dynamics: Any = None
_choose: Any = None
#: whether the kernel's level loops run on the flat views (vector code, (ii) checked
#: only when a built-in rule picks it) or on the (n, K, 2) arrays in scalar code, the
#: existence of (ii) checked with each increment: the first for a model whose rhs is
#: inlined into the kernel (its stores and the loops' vector loads are then scheduled
#: together), the second for an rhs called as a function, whose scalar stores a vector
#: load right after would wait for
_FLAT: Any = True


def _probe(t, x, inputs, params, i, f2, row, h, cparams):
    """The width probes of rule ``linear_width`` for component i (see its docstring): the
    increment with x_i collapsed to the upper and to the lower end of each cut, the other
    components as they are. Writes ``s_i`` and ``r_i`` into cparams; x is restored."""
    n, kk = x.shape[0], x.shape[1]
    for k in range(kk):
        row[k, 0] = x[i, k, 0]
        row[k, 1] = x[i, k, 1]
        x[i, k, 0] = row[k, 1]
    _rhs(t, x, inputs, params, i, f2)
    mid_hi = 0.5 * (f2[i, 0, 0] + f2[i, 0, 1])
    w_hi = f2[i, 0, 1] - f2[i, 0, 0]
    for k in range(kk):
        x[i, k, 0] = row[k, 0]
        x[i, k, 1] = row[k, 0]
    _rhs(t, x, inputs, params, i, f2)
    mid_lo = 0.5 * (f2[i, 0, 0] + f2[i, 0, 1])
    w_lo = f2[i, 0, 1] - f2[i, 0, 0]
    for k in range(kk):
        x[i, k, 0] = row[k, 0]
        x[i, k, 1] = row[k, 1]
    cparams[2 * n + 1 + i] = h * (mid_hi - mid_lo)
    cparams[3 * n + 1 + i] = h * 0.5 * (w_hi + w_lo)


def _increment(f, x, ff, i, h):
    """Make the increment of component i; returns whether branch (ii) exists (not _FLAT),
    else True (checked later, when needed: :func:`_step_component`)."""
    if _FLAT:
        kk = np.uint64(x.shape[1])
        base = _U2 * kk * np.uint64(i)
        _scale(ff, base, base + _U2 * kk, h)
        return True
    return _scale_check(f, x, i, h)


def _step_component(rule, fallback, x, g, xf, gf, i, ii, t, cparams, counts):
    """Choose and apply the branch of component i; returns (branch, finite).

    ``ii``: whether branch (ii) exists, checked by the caller unless _FLAT; with _FLAT it
    is checked here, before a user rule (its argument ``ii_exists``) and, for the built-in
    rules (which do not read it), only when they pick (ii). A chosen (ii) that does not
    exist becomes BRANCH_I or BRANCH_G (by ``fallback``), counted in COUNT_FALLBACK;
    BRANCH_G also counts as (ii) in COUNT_II.
    """
    kk = np.uint64(x.shape[1])
    base = _U2 * kk * np.uint64(i)
    if _FLAT and rule == USER:
        ii = _ii_exists(xf, gf, base, kk)
    if rule == USER:
        b = _choose(i, x, g, ii, t, cparams)
    else:
        b = builtin_choose(rule, i, x, g, ii, t, cparams)
    b = BRANCH_II if b != 0 else BRANCH_I
    if _FLAT and b == BRANCH_II and rule != USER:
        ii = _ii_exists(xf, gf, base, kk)
    if b == BRANCH_II and not ii:
        counts[i, COUNT_FALLBACK] += 1
        b = BRANCH_G if fallback == FALLBACK_G else BRANCH_I
    counts[i, COUNT_I if b == BRANCH_I else COUNT_II] += 1
    if _FLAT:
        return b, _apply(xf, gf, base, kk, b)
    return b, _apply_cuts(x, g, i, b)


def _integrate(problem, drive, t0, n_steps):
    """Advance ``problem.x`` by n_steps Euler steps from t0; returns (status, steps_done,
    failed_state).

    Step k starts at ``t = t0 + k h`` (no accumulated sum). Every ``drive.sample_every``
    steps the state and the branches of that step are stored. ``status`` is OK or DIVERGED
    (then x and aux hold the last finite state and ``failed_state`` the first non-finite
    component; counts and cparams include the failed step's choices). The state is not
    copied per step: the call keeps what it started from (x, aux, counts, cparams) and,
    when step k diverges, starts again from there, runs the k finite steps once more (bit
    for bit the same), keeps the state before step k and runs it again to fail as before.
    """
    # borrowed views: no reference-count atomics in the loop (see numba_internals.py)
    b = borrowed
    x, aux, counts = b(problem.x), b(problem.aux), b(problem.counts)
    params, cparams, order = b(problem.params), b(problem.cparams), b(problem.order)
    post_mask, inputs, work = b(problem.post_mask), b(problem.inputs), b(problem.work)
    row, taken = b(problem.row), b(problem.taken)
    aux0, counts0, cparams0 = b(problem.aux0), b(problem.counts0), b(problem.cparams0)
    h, rule, method, fallback = problem.h, problem.rule, problem.method, problem.fallback
    sig_kind, sig_par, sample_every = b(drive.kinds), b(drive.spar), drive.sample_every
    samples, branches = b(drive.samples), b(drive.branches)
    n = x.shape[0]
    n_aux = aux.shape[0]
    f, x0 = b(work[0]), b(work[1])
    probing = rule == LINEAR_WIDTH
    explicit = method == EXPLICIT
    f2 = b(work[2]) if probing else f
    kk = x.shape[1]
    xf, ff, x0f = x.reshape(x.size), f.reshape(f.size), x0.reshape(x0.size)
    _copy_flat(xf, x0f)
    _copy_flat(aux, aux0)
    _copy_flat(cparams, cparams0)
    for i in range(n):
        for c in range(3):
            counts0[i, c] = counts[i, c]
    size = x.size
    sf = samples.reshape(samples.size)
    to_sample = sample_every  # steps to the next sample (never 0 when sample_every is 0)
    failed_step, failed_state = -1, -1
    steps = n_steps
    k = 0
    while k < steps:
        if k == failed_step:  # the second run is at the failed step: keep the state before
            _copy_flat(xf, x0f)
            _copy_flat(aux, aux0)
        t = t0 + k * h
        for j in range(sig_kind.shape[0]):
            inputs[j] = value(sig_kind[j], sig_par, j, t)
        if n_aux > 0:
            _input_dynamics(inputs, aux, params)
        bad = -1
        fixed = 0
        # one stage (explicit: every component from f at the start of the step) or one per
        # component in ``order`` (semi-implicit); the probes have one call site, so that they
        # are inlined once (numba's inliner copies a callee's IR at a cost that grows with its
        # blocks times its variables, and the probes hold two right-hand sides)
        for stage in range(1 if explicit else order.shape[0]):
            if probing:  # explicit: every probe on the state at the start of the step
                lo, hi = (0, n) if explicit else (order[stage], order[stage] + 1)
                for i in range(lo, hi):
                    _probe(t, x, inputs, params, i, f2, row, h, cparams)
            if explicit:
                _rhs(t, x, inputs, params, -1, f)
                if rule == USER:  # it may read every increment: all before the first choice
                    for i in range(n):
                        taken[i] = _increment(f, x, ff, i, h)  # whether (ii) exists, till then
                for i in range(n):
                    if rule != USER:  # a built-in rule reads its component's increment only
                        taken[i] = _increment(f, x, ff, i, h)
                    ii = taken[i] != 0
                    br, fin = _step_component(
                        rule, fallback, x, f, xf, ff, i, ii, t, cparams, counts
                    )
                    taken[i] = br
                    if not fin and bad < 0:
                        bad = i
                fixed += _post(x, params, -1)
            else:
                i = order[stage]
                _rhs(t, x, inputs, params, i, f)
                ii = _increment(f, x, ff, i, h)
                br, fin = _step_component(rule, fallback, x, f, xf, ff, i, ii, t, cparams, counts)
                taken[i] = br
                if not fin and bad < 0:
                    bad = i
                if post_mask[i] != 0:
                    fixed += _post(x, params, i)
        if bad < 0 and fixed > 0:
            for i in range(n):
                for lv in range(kk):
                    if not (math.isfinite(x[i, lv, 0]) and math.isfinite(x[i, lv, 1])):
                        bad = i
        if bad >= 0:
            if failed_step < 0:  # the first run: again from the call's start, to this step
                failed_step, failed_state = k, bad
                _copy_flat(x0f, xf)
                _copy_flat(aux0, aux)
                _copy_flat(cparams0, cparams)
                for i in range(n):
                    for c in range(3):
                        counts[i, c] = counts0[i, c]
                steps = k + 1
                k = 0
                to_sample = sample_every
                continue
            _copy_flat(x0f, xf)  # the second run failed where the first did
            _copy_flat(aux0, aux)
            return DIVERGED, k, bad
        to_sample -= 1
        if to_sample == 0:  # a countdown: no integer division per step
            to_sample = sample_every
            s = (k + 1) // sample_every - 1
            _copy_flat(xf, sf[size * s : size * (s + 1)])
            for i in range(n):
                branches[s, i] = taken[i]
        k += 1
    if failed_step >= 0:
        return DIVERGED, failed_step, failed_state
    return OK, n_steps, -1


#: the helpers that the compiled copies of _integrate inline (each compiled once for all)
_INLINE = ("_probe", "_increment", "_step_component")
_KERNELS: dict[tuple[int, ...], Any] = {}


def kernel_for(rhs: Any, post: Any, input_dynamics: Any, choose: Any = None) -> Any:
    """The compiled kernel of one model's hooks (``choose``: a user rule, None for the
    built-in ones): made once per process, loaded from numba's cache when it holds it."""
    hooks = (rhs, post, input_dynamics, choose if choose is not None else choice.hukuhara)
    key = tuple(id(h) for h in hooks)
    kernel = _KERNELS.get(key)
    if kernel is None:
        kernel = _KERNELS[key] = _compile(hooks, names.label(rhs, choose))
    return kernel


def _compile(hooks: tuple[Any, ...], name_label: str) -> Any:
    files = names.source_files(hooks)
    name = names.kernel_name(name_label, files) if files else f"integrate_{name_label}"
    env = dict(globals())
    env.update(_rhs=hooks[0], _post=hooks[1], _input_dynamics=hooks[2], _choose=hooks[3])
    env.update(_FLAT=getattr(hooks[0], "targetoptions", {}).get("inline") == "always")
    inline = {} if config.DISABLE_JIT else {"inline": "always"}
    for helper in _INLINE:  # each copy calls its own hooks from its own helpers
        env[helper] = njit(**inline)(_clone(globals()[helper], env, helper))
    func = _clone(_integrate, env, name)
    return njit(SIGNATURE, cache=files is not None, nogil=True)(func)


def _clone(func: Any, env: dict[str, Any], name: str) -> pytypes.FunctionType:
    out = pytypes.FunctionType(func.__code__, env, name, func.__defaults__, func.__closure__)
    out.__qualname__ = name
    out.__doc__ = func.__doc__
    return out
