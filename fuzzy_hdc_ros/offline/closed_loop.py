"""The closed loop offline: the position controller against the model, tick by tick.

What ``hdc_node`` does with ``controller: pid`` (:class:`~fuzzy_hdc_ros.device.device.Device`,
``_step``), without ROS and without a clock. Each tick of period P = substeps * dt:

1. the loop (:class:`~fuzzy_hdc_ros.device.control_loop.ControlLoop`) sees the position cuts
   the previous tick ended with (what the device published after it), at model time t_j;
2. it computes U_j (plus ``delay_ticks`` ticks of output queue), which goes through the
   device's command check (:class:`~fuzzy_hdc_ros.device.commands.CommandInput`: the clamp
   to ``max_valve_voltage``);
3. the model advances by P with U_j (and F_d(t_j)) held: ``advance_held(substeps, ...)``.

So U_j = C(y(t_j)) acts on [t_j, t_j + P]: a sampled loop with a zero-order hold and no
computation delay (the controller runs between ticks). ``hdc_position_controller`` on a ROS
graph adds a tick whenever its U misses the device's next tick (``delay_ticks = 1``).

With the extension method (an :class:`~fuzzy_hdc_ros.solver.extension.ExtensionStepper`) the
loop sees the envelope's cuts, as ``hdc_node`` publishes them, and its one U drives every
crisp sample: the samples are the cylinders the fuzzy model admits under the valve command
of that one controller, not each cylinder under a controller of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fuzzy_hdc_ros.device.commands import CommandInput
from fuzzy_hdc_ros.device.control_loop import ControlLoop
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.solver.extension import ExtensionStepper
from fuzzy_hdc_ros.solver.integrate import Solution, Stepper


@dataclass
class ClosedLoopRun:
    """A closed-loop run: the states after every ``sample_every``-th tick (row 0: the
    initial state), and per row the setpoint, the measured position the controller saw
    at the start of the tick that ended there and the U applied in it (row 0: NaN, 0)."""

    solution: Solution
    setpoint: np.ndarray
    measured: np.ndarray
    u: np.ndarray
    period: float
    substeps: int

    def applied(self) -> AppliedInput:
        """The applied U as an input profile (for the plot and bag writers)."""
        return AppliedInput(self.solution.t, self.u, self.period)


class AppliedInput:
    """U(t) of a run: the U of the tick that ends at or after t (callable like a Signal)."""

    def __init__(self, t: np.ndarray, u: np.ndarray, period: float, text: str = "closed loop"):
        self._t, self._u, self._p, self.text = t, u, period, text

    def __call__(self, t: float) -> float:
        i = int(np.searchsorted(self._t, t - 1e-9 * self._p))
        return float(self._u[min(i, len(self._u) - 1)])


def run(
    stepper: Stepper | ExtensionStepper,
    loop: ControlLoop,
    substeps: int,
    t_end: float,
    disturbance: Callable[[float], float] | None = None,
    u_limit: float = 1.0,
    sample_every: int = 1,
    progress: bool = False,
) -> ClosedLoopRun:
    """Run ``stepper`` from its current time to ``t_end`` in ticks of ``substeps`` steps
    under ``loop``; U is clamped to ``u_limit`` as the device clamps commands. A divergence
    ends the run early (``solution.failure``)."""
    if substeps < 1 or sample_every < 1:
        raise InvalidInputError("substeps and sample_every must be >= 1")
    period = substeps * stepper.dt
    n_ticks = max(0, round((t_end - stepper.t) / period))
    n_rows = n_ticks // sample_every + 1
    shape = stepper.x.shape
    xs = np.empty((n_rows, *shape))
    xs[0] = stepper.x
    times = np.empty(n_rows)
    times[0] = stepper.t
    r = np.full(n_rows, np.nan)
    meas = np.full(n_rows, np.nan)
    us = np.zeros(n_rows)
    cmd = CommandInput(u_limit, 0.0)
    n_in = len(stepper.model.inputs)
    inputs = [0.0] * n_in
    bar = None
    if progress and n_ticks > 20_000:
        from tqdm import tqdm

        bar = tqdm(total=n_ticks, unit="tick", unit_scale=True, leave=False)
    failure, row = None, 0
    for j in range(n_ticks):
        t = stepper.t
        cmd.accept(loop.update(t, stepper.x[0]), 0)
        inputs[0] = cmd.current(0)
        if n_in > 1:
            inputs[1] = 0.0 if disturbance is None else float(disturbance(t))
        failure = stepper.advance_held(substeps, inputs)
        if failure is not None:
            break
        if (j + 1) % sample_every == 0:
            row += 1
            xs[row] = stepper.x
            times[row] = stepper.t
            r[row], meas[row], us[row] = _nan(loop.r), loop.y, inputs[0]
        if bar is not None and j % 1000 == 0:
            bar.update(1000)
    if bar is not None:
        bar.close()
    n = row + 1
    model = stepper.model
    sol = Solution(
        times[:n],
        xs[:n],
        np.full((n, model.n_states), -1, dtype=np.int8),
        stepper.counts.copy(),
        stepper.levels,
        model.state_names,
        failure,
    )
    return ClosedLoopRun(sol, r[:n], meas[:n], us[:n], period, substeps)


def _nan(v: float | None) -> float:
    return np.nan if v is None else v


def substeps_per_tick(rate_hz: float, dt: float) -> int:
    """Integer substeps of one tick (the device's rule: 1/(rate_hz*dt) must be an integer)."""
    from fuzzy_hdc_ros.device.config import substeps

    return substeps(rate_hz, dt)
