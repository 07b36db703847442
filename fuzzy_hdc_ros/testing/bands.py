"""A state of the device as a test reads it: :class:`Band`, one fuzzy number (its alpha-cuts),
and :class:`History`, the same state at every published tick, as numpy arrays.

A cut is taken at one of the device's alpha levels (``levels``, ascending from 0, the
support, to 1, the core); the cut of any other alpha is not held, and asking for it is a
ValueError naming the levels there are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: how close an alpha must be to a level to name it (the levels are linspace values)
ALPHA_TOL = 1e-9


def level_index(levels: np.ndarray, alpha: float) -> int:
    """The row of ``levels`` that is ``alpha``; ValueError when none is."""
    i = int(np.argmin(np.abs(levels - float(alpha))))
    if abs(levels[i] - float(alpha)) > ALPHA_TOL:
        names = ", ".join(f"{a:g}" for a in levels)
        raise ValueError(f"alpha = {alpha:g} is not one of the device's levels ({names})")
    return i


@dataclass(frozen=True)
class Band:
    """One state at one instant: ``bounds[i]`` is the cut ``[lo, hi]`` at ``levels[i]``.
    ``t`` is the model time (s) and ``stamp_ns`` the messages' ROS time stamp."""

    name: str
    t: float
    stamp_ns: int
    levels: np.ndarray
    bounds: np.ndarray

    def cut(self, alpha: float) -> tuple[float, float]:
        """The cut's bounds ``(lo, hi)`` at level ``alpha``."""
        lo, hi = self.bounds[level_index(self.levels, alpha)]
        return float(lo), float(hi)

    def support(self) -> tuple[float, float]:
        """The cut at alpha = 0."""
        return self.cut(0.0)

    def core(self) -> float:
        """The midpoint of the core (the cut at alpha = 1)."""
        lo, hi = self.cut(1.0)
        return 0.5 * (lo + hi)


@dataclass(frozen=True)
class History:
    """One state at every published tick since the device started: ``t`` (n,) model time
    (s), ``stamp_ns`` (n,) ROS time stamps, ``bounds`` (n, K, 2) the cuts at ``levels``."""

    name: str
    t: np.ndarray
    stamp_ns: np.ndarray
    levels: np.ndarray
    bounds: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def cut(self, alpha: float) -> tuple[np.ndarray, np.ndarray]:
        """The cut's bounds ``(lo, hi)`` at level ``alpha``, each (n,)."""
        b = self.bounds[:, level_index(self.levels, alpha)]
        return b[:, 0].copy(), b[:, 1].copy()

    def support(self) -> tuple[np.ndarray, np.ndarray]:
        return self.cut(0.0)

    def core(self) -> np.ndarray:
        """The core midpoints (n,)."""
        lo, hi = self.cut(1.0)
        return 0.5 * (lo + hi)

    def width(self, alpha: float = 0.0) -> np.ndarray:
        """The cut's width ``hi - lo`` at level ``alpha`` (n,)."""
        lo, hi = self.cut(alpha)
        return hi - lo

    def between(self, after: float = -np.inf, before: float = np.inf) -> History:
        """The instants with ``after <= t <= before``."""
        keep = (self.t >= after) & (self.t <= before)
        return History(self.name, self.t[keep], self.stamp_ns[keep], self.levels, self.bounds[keep])

    def at(self, i: int) -> Band:
        """Instant ``i`` as a :class:`Band`."""
        return Band(self.name, float(self.t[i]), int(self.stamp_ns[i]), self.levels, self.bounds[i])
