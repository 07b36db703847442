"""An independent reference of one crisp sample of the cylinder: the equations of docs/HDC.md
with the fuzzy signum's point at a fixed pick, integrated by scipy's stiff Radau solver at
tight tolerances, the end stops and the cavitation floor as events.

Nothing here comes from the package's step: no splitting, no velocity bound. With eps > 0
the friction is continuous in v, so the free motion is one ODE (also through reversals).
The piston is free, or stuck on a stop (impact: inelastic, position at the stop, velocity
0; released when the acceleration at v = 0 points away from the wall). A chamber pressure
that reaches the floor is held there while its rate points below it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from fuzzy_hdc_ros.models.hdc import HdcParams

RTOL = 1e-9
ATOL = np.array([1e-12, 1e-10, 1e-3, 1e-3])


def sign_at_pick(x: float, eps: float, delta: float, r: float, pick: float) -> float:
    """lo + pick (hi - lo) of the r-cut of equation (1)'s signum at x (docs/MODEL.md)."""
    if eps == 0.0:
        return 1.0 if x > 0 else -1.0
    if x <= -eps:
        return -1.0
    if x >= eps:
        return 1.0
    s = x / eps
    if s >= 0:
        w = delta * r * (1 - s)
        lo, hi = -1 + 2 * s + w, 1 - w
    else:
        w = delta * r * (1 + s)
        lo, hi = -1 + w, 1 + 2 * s - w
    return lo + pick * (hi - lo)


def orifice(x: float, dp: float) -> float:
    """R(x): sign(x) sqrt|x|, linear below dp."""
    if abs(x) < dp:
        return x / math.sqrt(dp)
    return math.copysign(math.sqrt(abs(x)), x)


@dataclass
class SampleReference:
    """One crisp sample: parameters, the command U(t) and load F(t), the picks and level."""

    p: HdcParams
    u: Callable[[float], float]
    load: Callable[[float], float]
    pick_v: float = 0.5
    pick_u: float = 0.5
    r: float = 0.0
    pieces: list = field(default_factory=list)
    impacts: list = field(default_factory=list)

    def f(self, t, z, stop, floor_a, floor_b):
        p = self.p
        y, v, pa, pb = z
        u = min(max(self.u(t), -1.0), 1.0)
        aa = p.piston_area_a
        ab = aa / p.area_ratio
        e = math.exp(-abs(v) / p.stribeck_velocity)
        s = sign_at_pick(v, p.eps, p.delta, self.r, self.pick_v)
        friction = p.viscous_friction * v + s * (p.coulomb_friction + p.stiction_friction * e)
        acc = (aa * pa - ab * pb - friction - self.load(t)) / p.mass
        yc = min(max(y, 0.0), p.stroke)
        va = p.pipe_volume + aa * yc
        vb = p.pipe_volume + ab * (p.stroke - yc)
        su = sign_at_pick(u, p.valve_eps, p.delta, self.r, self.pick_u)
        p0, pt, dp = p.supply_pressure, p.tank_pressure, p.sqrt_regularization
        qa = p.valve_flow_gain * orifice((p0 + pt - 2 * pa) / 2 * su + (p0 - pt) / 2, dp) * u
        qb = -p.valve_flow_gain * orifice((p0 + pt - 2 * pb) / 2 * -su + (p0 - pt) / 2, dp) * u
        if stop:
            v, acc, dy = 0.0, 0.0, 0.0
        else:
            dy = v
        dpa = 0.0 if floor_a else p.bulk_modulus / va * (qa - aa * v)
        dpb = 0.0 if floor_b else p.bulk_modulus / vb * (qb + ab * v)
        return np.array([dy, acc, dpa, dpb])

    def run(self, z0, t_end: float, switches: list[float]) -> SampleReference:
        p = self.p
        z = np.array(z0, dtype=float)
        t, stop, fa, fb = 0.0, 0, False, False
        ends = sorted({s for s in switches if 0 < s < t_end} | {t_end})
        for _ in range(100_000):
            if t >= t_end - 1e-15:
                return self
            t_next = next(s for s in ends if s > t + 1e-15)
            events, names = self._events(stop, fa, fb)
            sol = solve_ivp(lambda tt, zz, m=(stop, fa, fb): self.f(tt, zz, *m), (t, t_next), z,
                            method="Radau", rtol=RTOL, atol=ATOL, dense_output=True,
                            events=events, max_step=1e-3)  # fmt: skip
            if sol.status < 0:
                raise RuntimeError(sol.message)
            self.pieces.append((t, float(sol.t[-1]), sol.sol, stop))
            z, t = sol.y[:, -1].copy(), float(sol.t[-1])
            for name, te in zip(names, sol.t_events, strict=True):
                if not len(te):
                    continue
                if name in ("top", "bottom"):
                    stop = 1 if name == "top" else -1
                    z[0], z[1] = (p.stroke if stop > 0 else 0.0), 0.0
                    self.impacts.append(t)
                elif name == "release":
                    stop = 0
                elif name == "floor_a":
                    fa, z[2] = True, p.cavitation_pressure
                elif name == "floor_b":
                    fb, z[3] = True, p.cavitation_pressure
                elif name == "lift_a":
                    fa = False
                elif name == "lift_b":
                    fb = False
        raise RuntimeError("too many events")

    def _events(self, stop, fa, fb):
        p = self.p

        def ev(fun, direction):
            fun.terminal, fun.direction = True, direction
            return fun

        out, names = [], []
        if stop == 0:
            out += [ev(lambda t, z: z[0] - p.stroke, 1), ev(lambda t, z: z[0], -1)]
            names += ["top", "bottom"]
        else:

            def release(t, z):
                zz = z.copy()
                zz[1] = 0.0
                return -self.f(t, zz, 0, fa, fb)[1] * stop

            out.append(ev(release, 1))
            names.append("release")
        for i, held, name in ((2, fa, "a"), (3, fb, "b")):
            if held:
                out.append(ev(lambda t, z, i=i: self.f(t, z, stop, False, False)[i], 1))
                names.append(f"lift_{name}")
            else:
                out.append(ev(lambda t, z, i=i: z[i] - p.cavitation_pressure, -1))
                names.append(f"floor_{name}")
        return out, names

    def __call__(self, ts: np.ndarray) -> np.ndarray:
        out = np.empty((len(ts), 4))
        for k, t in enumerate(ts):
            _, _, sol, stop = next((q for q in self.pieces if q[0] <= t <= q[1]),
                                     self.pieces[-1])  # fmt: skip
            z = sol(t)
            if stop:
                z[0], z[1] = (self.p.stroke if stop > 0 else 0.0), 0.0
            out[k] = z
        return out
