"""The largest stable step of a model's linearized modes, per integrator (hand-written).

A model lists its stiff modes as :class:`StepLimit` values (``ModelSpec.step_limits``); each
says which mode, the formula, the parameters it reads and the largest stable step. The
formulas for a damped oscillator ``m x'' + c x' + k x = 0`` (``w^2 = k/m``, ``d = c/m``),
as the integrators step it:

- explicit Euler (``I + dt A``; Jury's test on ``trace = 2 - dt d``,
  ``det = 1 - dt d + dt^2 w^2``): stable for ``dt w^2 < d`` and, when ``d^2 > 4 w^2``,
  below the smaller root of ``w^2 dt^2 / 2 - d dt + 2``, ``4 / (d + sqrt(d^2 - 4 w^2))``
  (about ``2 / d`` for a heavily damped mode);
- semi-implicit Euler (the velocity first, the spring state with the new velocity:
  ``det = 1 - dt d``, ``trace = 2 - dt d - dt^2 w^2``): stable for ``dt d < 2`` and
  ``dt^2 w^2 + 2 dt d < 4``, i.e. ``dt < 4 / (sqrt(d^2 + 4 w^2) + d)`` (``2 / w`` without
  damping);
- the attainable set's kick-drift-kick step (:mod:`fuzzy_hdc_ros.solver.ensemble_kernels`:
  the damping in each half kick by the linearized trapezoidal rule, the spring in the drift):
  the largest step at which the spectral radius of its 2 x 2 step matrix stays <= 1, found
  by bisection (``2 / w`` without damping; damping only widens it).

A first-order relaxation ``p' = -lambda p`` stepped explicitly is stable for
``dt lambda < 2`` (:func:`relaxation_dt`); the fuzzy widths of a damped velocity under the
gH methods need ``dt d < 1`` (:func:`damping_dt`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError

#: the integrators a limit is stated for (gH methods, and the attainable set's samples)
EXPLICIT, SEMI_IMPLICIT, EXTENSION = "explicit", "semi-implicit", "extension"
#: bisection steps of :func:`kdk_dt` (relative resolution 2**-60)
_BISECT = 60


@dataclass(frozen=True)
class StepLimit:
    """One mode's bound on the step: ``dt < dt_max`` (s). ``mode`` names the mode,
    ``formula`` the bound as text, ``params`` the parameter values it reads (name -> value,
    the end of a fuzzy parameter's support that binds)."""

    mode: str
    formula: str
    dt_max: float
    params: Mapping[str, float] = field(default_factory=dict)

    def describe(self) -> str:
        """``mode: formula = dt_max s (name = value, ...)``, one line."""
        named = ", ".join(f"{n} = {v:.4g}" for n, v in self.params.items())
        return f"{self.mode}: {self.formula} = {self.dt_max:.3g} s ({named})"


def relaxation_dt(rate: float) -> float:
    """Largest stable explicit step of ``p' = -rate p``: ``2 / rate`` (inf for rate <= 0)."""
    return 2.0 / rate if rate > 0 else math.inf


def damping_dt(d: float) -> float:
    """Largest gH step of ``v' = -d v`` with fuzzy widths: ``1 / d`` (inf for d <= 0). The
    Euler step of a cut subtracts ``dt d`` times its width (branch (ii) of the gH
    difference); past ``dt d = 1`` that difference does not exist and the widths grow."""
    return 1.0 / d if d > 0 else math.inf


def oscillator_dt(method: str, w2: float, d: float) -> float:
    """Largest stable step of the damped oscillator (``w^2 = k/m`` in 1/s^2, ``d = c/m`` in
    1/s) for ``method`` (module docstring). 0 when no step is stable (explicit, d = 0)."""
    if method == EXPLICIT:
        if w2 <= 0:
            return relaxation_dt(d)
        w = math.sqrt(w2)
        if d < 2.0 * w:
            return d / w2
        # the smaller root in the form that does not cancel (nor overflow for huge d)
        return 4.0 / (d + math.sqrt(d - 2.0 * w) * math.sqrt(d + 2.0 * w))
    if method == SEMI_IMPLICIT:
        if w2 <= 0:
            return relaxation_dt(d)
        return 4.0 / (math.hypot(d, 2.0 * math.sqrt(w2)) + d)
    if method == EXTENSION:
        return kdk_dt(w2, d)
    raise InvalidInputError(f"unknown integrator {method!r}")


def kdk_matrix(h: float, w2: float, d: float) -> np.ndarray:
    """The step matrix on (velocity, spring force per mass) of one kick-drift-kick step of
    length h: half kicks ``v += (h/2) (f - d v) / (1 + (h/4) d)``, drift ``f -= h w^2 v``."""
    g = 0.5 * h / (1.0 + 0.25 * h * d)
    kick = np.array([[1.0 - g * d, g], [0.0, 1.0]])
    drift = np.array([[1.0, 0.0], [-h * w2, 1.0]])
    return kick @ drift @ kick


def _kdk_stable(h: float, w2: float, d: float) -> bool:
    return float(np.max(np.abs(np.linalg.eigvals(kdk_matrix(h, w2, d))))) <= 1.0 + 1e-12


def kdk_dt(w2: float, d: float) -> float:
    """Largest stable kick-drift-kick step (bisection from ``2 / w``, which is stable
    without damping; inf without a spring: the trapezoidal kicks are A-stable)."""
    if w2 <= 0:
        return math.inf
    lo = 2.0 / math.sqrt(w2) * (1.0 - 1e-12)
    hi = lo
    for _ in range(200):  # bounded: the damping widens the range by a finite factor
        hi *= 2.0
        if not _kdk_stable(hi, w2, d):
            break
        lo = hi
    else:
        return math.inf
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _kdk_stable(mid, w2, d) else (lo, mid)
    return lo


def check_step(limits: Sequence[StepLimit], dt: float, name: str) -> None:
    """InvalidInputError, one line, when ``dt`` (the step parameter ``name``) is at or above
    a limit: the mode, its formula with the parameters it reads, and the largest stable
    step of all limits."""
    bad = [lim for lim in limits if not dt < lim.dt_max]
    if not bad:
        return
    worst = min(bad, key=lambda lim: lim.dt_max)
    largest = min(lim.dt_max for lim in limits)
    also = f" (and {len(bad) - 1} more limit(s))" if len(bad) > 1 else ""
    raise InvalidInputError(
        f"{name} = {dt:g} s is unstable: {worst.describe()}{also}; the largest stable "
        f"{name} is below {largest:.3g} s"
    )
