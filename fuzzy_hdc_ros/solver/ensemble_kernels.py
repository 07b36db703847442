"""The compiled step of an ensemble of crisp samples: Strang splitting with linearly
implicit sub-steps, and the per-level envelope of the samples at output times.

One step of length h for every sample (:mod:`fuzzy_hdc_ros.models.crisp`: kick group K,
drift group D)::

    kick  h/2:  x_K += (h/2) f_K / (1 - (h/4) min(J_KK, 0)),  then the bound
    drift h:    x_D += h f_D / (1 - (h/2) min(J_DD, 0)),       then the constraints
    kick  h/2:  as the first

Each sub-step is the linearized trapezoidal rule on its group (second order, A-stable in
the diagonal terms: the friction band, the orifices near zero pressure drop, the stop
relaxation), the positive diagonal terms (negative damping) stay explicit, and the Strang
composition is second order and keeps the hydraulic oscillation undamped for ``w h < 2``.
The bound keeps the velocity from carrying the position through an end stop in the drift.
States whose rate does not depend on themselves (``CrispModel.plain``: the position) skip the
implicit factor. Kick-drift-kick measured faster here than drift-kick-drift: the chamber
rates (two square roots, volume divisions) cost more than the friction's with its vector
``exp``.
The loops run over blocks of samples, all steps of a call for one block at a time (its data
stays in the cache), the sample index innermost and unsigned (numba compiles a signed index
with a negative-index wrap-around, which keeps LLVM from vectorizing the loop). Each shipped
model has a cached entry point below; :func:`entry` compiles one for any other
:class:`CrispModel`.
"""

from __future__ import annotations

import contextlib
import math
import os
from typing import NamedTuple

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy import signum
from fuzzy_hdc_ros.models import crisp as crisp_module
from fuzzy_hdc_ros.models import dry_friction_crisp, hdc_crisp
from fuzzy_hdc_ros.models.crisp import CrispModel

#: samples per block: the block's states, rows and scratch stay in the L1/L2 cache
BLOCK = 256


class Problem(NamedTuple):
    """The samples: states (n, S), per-sample rows (rows, S), constants, level index (S,)
    ascending, and whether each sample belongs to the half design (S,) uint8."""

    x: np.ndarray
    p: np.ndarray
    c: np.ndarray
    level: np.ndarray
    half: np.ndarray


class Envelope(NamedTuple):
    """Per output time o, state i and level k: ``lo_hi[o, i, k] = [min, max]`` over the
    samples *of* level k (the caller nests them), the same over the half design, and the
    sample holding each bound (``hold``; shape (0, ...) when not tracked)."""

    lo_hi: np.ndarray
    half: np.ndarray
    hold: np.ndarray


@njit(cache=True, inline="always", error_model="numpy")
def _update(x, f, jac, stiff, plain, h, a, b):
    """The linearized trapezoidal rule over h for the states of one group: ``stiff`` ones
    with their diagonal Jacobian, ``plain`` ones (a Jacobian of 0) as ``x + h f``."""
    for i in stiff:
        for s in range(a, b):
            x[i, s] += h * f[i, s - a] / (1.0 - 0.5 * h * min(jac[i, s - a], 0.0))
    for i in plain:
        for s in range(a, b):
            x[i, s] += h * f[i, s - a]


@njit(cache=True, inline="always", error_model="numpy")
def _kick(accel, bound, groups, pr, u, dt, a, b, f, jac, work):
    """The kick group over dt / 2, then the bound for the next drift (of dt)."""
    accel(pr.x, pr.p, pr.c, u, a, b, f, jac, work)
    _update(pr.x, f, jac, groups[0], groups[1], 0.5 * dt, a, b)
    bound(pr.x, pr.c, dt, a, b)


@njit(cache=True, inline="always", error_model="numpy")
def _drift(rates, constrain, groups, pr, u, dt, a, b, f, jac, work):
    """The drift group over dt (the kick group frozen), then the constraints."""
    rates(pr.x, pr.p, pr.c, u, dt, a, b, f, jac, work)
    _update(pr.x, f, jac, groups[2], groups[3], dt, a, b)
    constrain(pr.x, pr.c, a, b)


@njit(cache=True, inline="always", error_model="numpy")
def _collect(pr, a, b, o, env):
    """Merge samples [a, b) into the envelope of output o."""
    x = pr.x
    track = env.hold.shape[0] > 0
    for s in range(a, b):
        k = pr.level[s]
        in_half = pr.half[s] != 0
        for i in range(x.shape[0]):
            v = x[i, s]
            if v < env.lo_hi[o, i, k, 0]:
                env.lo_hi[o, i, k, 0] = v
                if track:
                    env.hold[o, i, k, 0] = s
            if v > env.lo_hi[o, i, k, 1]:
                env.lo_hi[o, i, k, 1] = v
                if track:
                    env.hold[o, i, k, 1] = s
            if in_half:
                env.half[o, i, k, 0] = min(env.half[o, i, k, 0], v)
                env.half[o, i, k, 1] = max(env.half[o, i, k, 1], v)


@njit(cache=True, inline="always", error_model="numpy")
def _run(accel, rates, bound, constrain, groups, n_work, pr, inputs, dt, lo, hi, every, env):
    """Advance samples [lo, hi) by ``len(inputs)`` steps (inputs[step]: the crisp inputs of
    that step); every ``every`` steps (0: never) merge them into ``env``. Returns the index
    of the first sample with a non-finite state after the call, or -1."""
    n_steps = inputs.shape[0]
    n = pr.x.shape[0]
    nb = max(1, min(BLOCK, hi - lo))
    f = np.zeros((n, nb))
    jac = np.zeros((n, nb))
    work = np.empty((n_work, nb))
    for first in range(lo, hi, BLOCK):
        # unsigned sample indices: no negative-index wrap-around, so the loops vectorize
        a = np.uint64(first)
        b = np.uint64(min(first + BLOCK, hi))
        for step in range(n_steps):
            u = inputs[step]
            _kick(accel, bound, groups, pr, u, dt, a, b, f, jac, work)
            _drift(rates, constrain, groups, pr, u, dt, a, b, f, jac, work)
            _kick(accel, bound, groups, pr, u, dt, a, b, f, jac, work)
            if every > 0 and (step + 1) % every == 0:
                _collect(pr, a, b, (step + 1) // every - 1, env)
    for s in range(lo, hi):
        for i in range(n):
            if not math.isfinite(pr.x[i, s]):
                return s
    return -1


@njit(cache=True, nogil=True)
def reset(env):
    """Every bound of ``env`` back to (+inf, -inf), every holder to -1."""
    for a in (env.lo_hi, env.half):
        flat = a.reshape(-1, 2)
        for q in range(flat.shape[0]):
            flat[q, 0] = math.inf
            flat[q, 1] = -math.inf
    env.hold.reshape(-1)[:] = -1


@njit(cache=True, nogil=True)
def merge(dst, src):
    """``dst`` becomes the envelope of ``dst`` and ``src`` (per own level, holders kept)."""
    a, b = dst.lo_hi.reshape(-1, 2), src.lo_hi.reshape(-1, 2)
    track = dst.hold.shape[0] > 0
    ha, hb = dst.hold.reshape(-1, 2), src.hold.reshape(-1, 2)
    for q in range(a.shape[0]):
        if b[q, 0] < a[q, 0]:
            a[q, 0] = b[q, 0]
            if track:
                ha[q, 0] = hb[q, 0]
        if b[q, 1] > a[q, 1]:
            a[q, 1] = b[q, 1]
            if track:
                ha[q, 1] = hb[q, 1]
    c, d = dst.half.reshape(-1, 2), src.half.reshape(-1, 2)
    for q in range(c.shape[0]):
        c[q, 0] = min(c[q, 0], d[q, 0])
        c[q, 1] = max(c[q, 1], d[q, 1])


@njit(cache=True, nogil=True)
def nest(env):
    """In place: level k's bounds (and holders) over the samples of levels >= k."""
    n_out, n, k = env.lo_hi.shape[0], env.lo_hi.shape[1], env.lo_hi.shape[2]
    track = env.hold.shape[0] > 0
    for o in range(n_out):
        for i in range(n):
            for j in range(k - 2, -1, -1):
                for a, hold in ((env.lo_hi, True), (env.half, False)):
                    if a[o, i, j + 1, 0] < a[o, i, j, 0]:
                        a[o, i, j, 0] = a[o, i, j + 1, 0]
                        if hold and track:
                            env.hold[o, i, j, 0] = env.hold[o, i, j + 1, 0]
                    if a[o, i, j + 1, 1] > a[o, i, j, 1]:
                        a[o, i, j, 1] = a[o, i, j + 1, 1]
                        if hold and track:
                            env.hold[o, i, j, 1] = env.hold[o, i, j + 1, 1]


@njit(cache=True, nogil=True)
def growth(full, half, out, width):
    """Per output o and state i: ``out[o, i]`` how far ``full`` reaches beyond ``half`` (the
    largest over levels and both bounds, >= 0), ``width[o, i]`` the support width."""
    for o in range(full.shape[0]):
        for i in range(full.shape[1]):
            g = 0.0
            for j in range(full.shape[2]):
                g = max(g, half[o, i, j, 0] - full[o, i, j, 0], full[o, i, j, 1] - half[o, i, j, 1])
            out[o, i] = g
            width[o, i] = full[o, i, 0, 1] - full[o, i, 0, 0]


def _groups(crisp: CrispModel) -> tuple[np.ndarray, ...]:
    """(kick with a Jacobian, kick without, drift with, drift without) as constant index
    arrays (numba cannot loop over an empty tuple)."""

    def arr(states) -> np.ndarray:
        return np.array(list(states), dtype=np.uint64)

    return (arr(i for i in crisp.kick if i not in crisp.plain),
            arr(i for i in crisp.kick if i in crisp.plain),
            arr(i for i in crisp.drift if i not in crisp.plain),
            arr(i for i in crisp.drift if i in crisp.plain))  # fmt: skip


_HDC, _DRY = _groups(hdc_crisp.CRISP), _groups(dry_friction_crisp.CRISP)


@njit(cache=True, nogil=True, error_model="numpy")
def run_hdc(pr, inputs, dt, lo, hi, every, env):
    """:func:`_run` for the cylinder (:mod:`fuzzy_hdc_ros.models.hdc_crisp`)."""
    m = hdc_crisp
    return _run(m.accel, m.rates, m.bound, m.constrain, _HDC, 1,
                pr, inputs, dt, lo, hi, every, env)  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy")
def run_dry_friction(pr, inputs, dt, lo, hi, every, env):
    """:func:`_run` for dry friction (:mod:`fuzzy_hdc_ros.models.dry_friction_crisp`)."""
    m = dry_friction_crisp
    return _run(m.accel, m.rates, m.bound, m.constrain, _DRY, 1,
                pr, inputs, dt, lo, hi, every, env)  # fmt: skip


_CACHED = {id(hdc_crisp.CRISP): run_hdc, id(dry_friction_crisp.CRISP): run_dry_friction}


def _drop_stale_cache() -> None:
    """Delete this module's numba cache when a module it inlines changed after it was
    written: numba checks only the time stamp of the file that defines a cached function,
    and the entry points above inline the crisp models' code."""
    stats = getattr(run_hdc, "stats", None)
    if stats is None:  # NUMBA_DISABLE_JIT: plain Python, no cache
        return
    deps = (hdc_crisp, dry_friction_crisp, crisp_module, signum)
    newest = max(os.path.getmtime(m.__file__) for m in deps)
    folder = stats.cache_path
    stem = f"{__name__.rsplit('.', 1)[-1]}."
    try:
        stale = [f for f in os.listdir(folder) if f.startswith(stem) and f.endswith(".nbi")
                 and os.path.getmtime(os.path.join(folder, f)) < newest]  # fmt: skip
    except OSError:  # no cache folder yet
        return
    for f in stale:
        with contextlib.suppress(OSError):
            os.remove(os.path.join(folder, f))


_drop_stale_cache()


def entry(crisp: CrispModel):
    """The compiled entry point for a crisp model: the cached one of a shipped model, else
    one compiled now (not cached on disk)."""
    if id(crisp) in _CACHED:
        return _CACHED[id(crisp)]
    accel, rates, bound, constrain = crisp.accel, crisp.rates, crisp.bound, crisp.constrain
    groups, n_work = _groups(crisp), int(crisp.n_work)

    @njit(nogil=True, error_model="numpy")
    def run(pr, inputs, dt, lo, hi, every, env):  # pragma: no cover - compiled
        return _run(accel, rates, bound, constrain, groups, n_work,
                    pr, inputs, dt, lo, hi, every, env)  # fmt: skip

    _CACHED[id(crisp)] = run
    return run
