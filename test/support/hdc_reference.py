"""An independent reference of the crisp cylinder: the equations of docs/HDC.md integrated by
scipy's stiff Radau solver at tight tolerances, the end stops as events and a stuck mode.

Nothing here comes from the model's code: no step order, no velocity bound. The piston is
either free (the ODE, with the position, velocity, both pressures and the valve states) or
stuck (position fixed, velocity 0, the pressures and the valve still evolve). Free motion
ends at a stop (event y = 0 or y = H: inelastic impact, stuck there) or when the velocity
would change sign (the scenario is then outside what this reference covers: it raises).
A stuck piston is released when the net force exceeds the static friction F_c + F_s in a
direction the stop allows. The crisp model (eps = valve_eps = 0) has Sgn(x) = +1 for x > 0
and -1 otherwise. The command U is piecewise constant: the run is split at its switches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from fuzzy_hdc_ros.models.hdc import HdcParams

FREE, STUCK = "free", "stuck"
#: state vector: position, velocity, pA, pB, spool position, spool rate
Y, V, PA, PB, XS, XR = range(6)
#: Radau tolerances: about 4e-8 of each state's range against rtol = 1e-10 in the impact
#: scenario of test_hdc_physics.py, 1000 times below the kernel's error at dt = 1e-6 s
RTOL = 1e-8
ATOL = np.array([1e-11, 1e-9, 1e-2, 1e-2, 1e-11, 1e-8])


def sgn(x: float) -> float:
    """The crisp sign of equation (1) (eps = 0): -1 at 0."""
    return 1.0 if x > 0.0 else -1.0


def reg_sqrt(x: float, dp: float) -> float:
    """R(x) = sign(x) sqrt|x|, linear x / sqrt(dp) for |x| < dp."""
    if abs(x) < dp:
        return x / math.sqrt(dp)
    return math.copysign(math.sqrt(abs(x)), x)


@dataclass
class Piece:
    """One solve_ivp span: its dense output and the mode."""

    t0: float
    t1: float
    sol: object
    mode: str
    stuck_at: float = 0.0


@dataclass
class Reference:
    p: HdcParams
    u_switches: list[tuple[float, float]]
    fd: float = 0.0
    pieces: list[Piece] = field(default_factory=list)
    impacts: list[float] = field(default_factory=list)
    releases: list[float] = field(default_factory=list)

    # ---- the equations -------------------------------------------------------------------
    def u_at(self, t: float) -> float:
        u = 0.0
        for ts, us in self.u_switches:
            if t >= ts:
                u = us
        return min(max(u, -1.0), 1.0)

    def spool(self, z: np.ndarray, u: float) -> float:
        return u if self.p.valve_order == 0 else min(max(z[XS], -1.0), 1.0)

    def flows(self, z: np.ndarray, u: float) -> tuple[float, float]:
        """Oil flow into A and into B from the valve and the leakage (m^3/s)."""
        p = self.p
        xv = self.spool(z, u)
        p0, pt, dp = p.supply_pressure, p.tank_pressure, p.sqrt_regularization
        pa, pb = z[PA], z[PB]
        a_a = reg_sqrt((p0 + pt - 2 * pa) / 2 * sgn(xv) + (p0 - pt) / 2, dp)
        a_b = reg_sqrt((p0 + pt - 2 * pb) / 2 * sgn(-xv) + (p0 - pt) / 2, dp)
        q_a = p.valve_flow_gain * a_a * xv + p.valve_leakage * (p0 + pt - 2 * pa)
        q_b = -p.valve_flow_gain * a_b * xv + p.valve_leakage * (p0 + pt - 2 * pb)
        q_i = p.piston_leakage * (pa - pb)  # from A to B across the piston
        return q_a - q_i, q_b + q_i

    def net_force(self, z: np.ndarray) -> float:
        """Hydraulic force minus the load (N), without friction."""
        p = self.p
        return p.piston_area_a * z[PA] - p.piston_area_a / p.area_ratio * z[PB] - self.fd

    def friction(self, v: float, direction: float) -> float:
        """F_f at the velocity v of a piston moving in ``direction`` (the sign of v: free
        motion ends before v changes sign, so Sgn(v) is that constant, also at v = 0)."""
        p = self.p
        return p.viscous_friction * v + direction * (
            p.coulomb_friction + p.stiction_friction * math.exp(-abs(v) / p.stribeck_velocity)
        )

    def rhs(self, t: float, z: np.ndarray, mode: str, direction: float) -> np.ndarray:
        p = self.p
        u = self.u_at(t)
        y = min(max(z[Y], 0.0), p.stroke)
        v = z[V] if mode == FREE else 0.0
        aa, ab = p.piston_area_a, p.piston_area_a / p.area_ratio
        q_a, q_b = self.flows(z, u)
        va = p.pipe_volume + aa * y
        vb = p.pipe_volume + ab * (p.stroke - y)
        dz = np.zeros(6)
        if mode == FREE:
            dz[Y] = v
            dz[V] = (self.net_force(z) - self.friction(v, direction)) / p.mass
        dz[PA] = p.bulk_modulus / va * (q_a - aa * v)
        dz[PB] = p.bulk_modulus / vb * (q_b + ab * v)
        w = 2 * math.pi * p.valve_bandwidth
        if p.valve_order == 1:
            dz[XS] = w * (u - z[XS])
        elif p.valve_order == 2:
            dz[XS] = z[XR]
            dz[XR] = w * w * (u - z[XS]) - 2 * p.valve_damping * w * z[XR]
        return dz

    # ---- modes and events ----------------------------------------------------------------
    def release_direction(self, z: np.ndarray, at: float) -> float:
        """+1 / -1 when a stuck piston at ``at`` starts to move that way, else 0."""
        f, stat = self.net_force(z), self.p.coulomb_friction + self.p.stiction_friction
        if f > stat and at < self.p.stroke:
            return 1.0
        if f < -stat and at > 0.0:
            return -1.0
        return 0.0

    def _free_events(self, direction: float):
        h = self.p.stroke

        def top(t, z):
            return z[Y] - h

        def bottom(t, z):
            return z[Y]

        def reversal(t, z):
            return z[V]

        for ev, d in ((top, 1.0), (bottom, -1.0), (reversal, -direction)):
            ev.terminal = True
            ev.direction = d
        return [top, bottom, reversal]

    def _stuck_events(self, at: float):
        stat = self.p.coulomb_friction + self.p.stiction_friction

        def up(t, z):
            return self.net_force(z) - stat

        def down(t, z):
            return self.net_force(z) + stat

        up.terminal = down.terminal = True
        up.direction, down.direction = 1.0, -1.0
        events = []
        if at < self.p.stroke:
            events.append(up)
        if at > 0.0:
            events.append(down)
        return events

    def run(self, z0: np.ndarray, t_end: float) -> Reference:
        """Integrate from t = 0 (z0: y, v, pA, pB, spool, spool rate) to t_end."""
        z = np.array(z0, dtype=float)
        t = 0.0
        mode, at, direction = FREE, 0.0, math.copysign(1.0, z[V]) if z[V] else 0.0
        if z[V] == 0.0:
            at = z[Y]
            mode = STUCK
            d = self.release_direction(z, at)
            if d:
                mode, direction = FREE, d
        switches = [*sorted(ts for ts, _ in self.u_switches if 0.0 < ts < t_end), t_end]
        for _ in range(10_000):
            if t >= t_end:
                return self
            t_next = next(ts for ts in switches if ts > t)
            events = self._free_events(direction) if mode == FREE else self._stuck_events(at)
            sol = solve_ivp(
                lambda tt, zz, m=mode, d=direction: self.rhs(tt, zz, m, d), (t, t_next), z,
                method="Radau",
                rtol=RTOL, atol=ATOL, dense_output=True, events=events,
            )  # fmt: skip
            if sol.status < 0:
                raise RuntimeError(sol.message)
            self.pieces.append(Piece(t, sol.t[-1], sol.sol, mode, at))
            z, t = sol.y[:, -1].copy(), float(sol.t[-1])
            if sol.status == 0:
                continue
            name = next(ev.__name__ for ev, te in zip(events, sol.t_events, strict=True) if len(te))
            if name == "reversal":
                raise ValueError(f"the piston reverses mid-stroke at t = {t:.6g} s")
            if name in ("top", "bottom"):
                at = self.p.stroke if name == "top" else 0.0
                z[Y], z[V] = at, 0.0
                self.impacts.append(t)
                mode = STUCK
                d = self.release_direction(z, at)
                if d:
                    mode, direction = FREE, d
            else:  # released
                mode, direction = FREE, 1.0 if name == "up" else -1.0
                self.releases.append(t)
        raise RuntimeError("too many mode changes")

    def __call__(self, ts: np.ndarray) -> np.ndarray:
        """States (len(ts), 6) at the times ts (within the run)."""
        out = np.empty((len(ts), 6))
        for i, t in enumerate(ts):
            piece = next((pc for pc in self.pieces if pc.t0 <= t <= pc.t1), self.pieces[-1])
            z = piece.sol(t)
            if piece.mode == STUCK:
                z[Y], z[V] = piece.stuck_at, 0.0
            out[i] = z
        return out
