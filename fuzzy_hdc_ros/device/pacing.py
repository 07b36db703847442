"""Tick pacing: how many ticks a timer callback runs so the model keeps pace with a clock.

Tick j advances the model from j*P to (j+1)*P (P = substeps * dt) and is due when the clock
reaches start + (j+1)*P. A callback runs every tick that is due, at most
``max_catch_up`` at once (the ones after the first are *late*); when the backlog exceeds
``max_lag`` seconds it is dropped (*dropped* ticks: the model then lags the clock by that
much for good, as after a pause). A clock that jumps back (a restarted simulation) re-bases
the schedule. Pure Python; times are integer nanoseconds of the pacing clock.

With ``publish_clock`` the pacing clock is the device's own :class:`ModelClock`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Pacer:
    """The tick schedule of one run (from start or the last reset)."""

    period_ns: float
    max_catch_up: int = 20
    max_lag: float = 0.5
    start_ns: int | None = None
    slots: int = 0  # schedule slots consumed (ticks run + ticks dropped)
    ticks: int = 0
    late: int = 0
    dropped: int = 0
    lag_s: float = 0.0
    last_now: int = 0

    def plan(self, now_ns: int) -> int:
        """Ticks to run now (0 when none is due)."""
        if self.start_ns is None:
            self.rebase(now_ns)
            return 0
        if now_ns < self.last_now:
            self.rebase(now_ns)
        self.last_now = now_ns
        due = int((now_ns - self.start_ns) // self.period_ns)
        backlog = due - self.slots
        if backlog <= 0:
            self.lag_s = 0.0
            return 0
        if backlog * self.period_ns * 1e-9 > self.max_lag:
            skip = backlog - 1
            self.dropped += skip
            self.slots += skip
            backlog = 1
        n = min(backlog, self.max_catch_up)
        self.slots += n
        self.ticks += n
        self.late += n - 1
        self.lag_s = (backlog - n) * self.period_ns * 1e-9
        return n

    def rebase(self, now_ns: int) -> None:
        """Keep the ticks done, restart the schedule at ``now_ns`` (start, resume, clock jump)."""
        # in integers: a wall-clock time (about 1.7e18 ns) has no exact float
        self.start_ns = int(now_ns) - round(self.slots * self.period_ns)
        self.last_now = now_ns
        self.lag_s = 0.0


class ModelClock:
    """The device's own time source (``publish_clock``): a steady clock times
    ``real_time_factor``, integer nanoseconds from 0. ``steady`` gives the steady time."""

    def __init__(self, steady: Callable[[], int], rate: float) -> None:
        self._steady = steady
        self.rate = float(rate)
        self._ref = (steady(), 0)  # (steady, model) at the last change of rate or hold

    def now(self) -> int:
        steady0, model0 = self._ref
        return model0 + int((self._steady() - steady0) * self.rate)

    def set_rate(self, rate: float) -> None:
        """Change the factor from now on (the clock does not jump)."""
        self._ref = (self._steady(), self.now())
        self.rate = float(rate)

    def hold(self, t_ns: int) -> None:
        """Set the clock back to ``t_ns`` (a device that falls behind slows its own clock
        instead of dropping ticks)."""
        self._ref = (self._steady(), int(t_ns))

    def wall_s(self, model_s: float) -> float:
        """Steady seconds in which ``model_s`` model seconds pass."""
        return model_s / self.rate
