"""The attainable set of dry friction against a dense reference (``dry_friction_dense.py``).

config/dry_friction_uncertain.yaml (fuzzy a, mu and input offset d; y0 = 0, v0 = 1), u = sin t.
The reference is a grid of every checked cut box: 7 values of each parameter and the picks
0, 1/2, 1, each a trajectory of an independent integrator (the trapezoidal rule with the
signum's pieces solved exactly). The attainable set's envelope (the
default design: vertices, edge points, two rounds of refinement) must reach the grid's
extremes within 1 % of the width at every output time where the width is at least 1 % of its
largest value (the missed extremes lie on edges of the box with extreme picks: the vertices
alone miss by more, shown too).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from dry_friction_dense import trajectories

from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.number import cuts_at
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import parse

PARAMS = {"a": (0.8, 0.9, 1.1, 1.2), "mu": (0.32, 0.36, 0.44, 0.48),
          "disturbance_spread": (-0.05, 0.0, 0.0, 0.05), "eps": 1e-4, "delta": 0.6}  # fmt: skip
K, T, OUT = 11, 10.0, 0.01
CHECKED = (0, 5, 10)
GRID = 7
#: both integrators' steps (the reference's h = 2 STEP): fine, because the check includes
#: times where the set has collapsed to 1 % of its width, where their own errors would count
STEP = 2.5e-5


@pytest.fixture(scope="module")
def dense():
    lv = alpha_levels(K)
    ref = {}
    for k in CHECKED:
        cuts = [
            cuts_at(*PARAMS[n], np.array([lv[k]]))[0] for n in ("a", "mu", "disturbance_spread")
        ]
        axes = [np.linspace(lo, hi, GRID) for lo, hi in cuts] + [np.array([0.0, 0.5, 1.0])]
        pts = np.array(list(itertools.product(*axes)))
        h = 2 * STEP
        x = trajectories(pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3], lv[k], 0.0, 1.0, np.sin, h,
                         round(T / h), round(OUT / h), PARAMS["eps"], PARAMS["delta"])  # fmt: skip
        ref[k] = np.stack([x.min(axis=2), x.max(axis=2)], axis=-1)  # (n_out, 2, 2)
    return ref


def shortfall(env: np.ndarray, ref: dict) -> float:
    """The largest amount by which the envelope falls short of the reference, relative to
    the reference width, over the checked levels, both states and every output time where
    that width is at least 1 % of its largest value."""
    worst = 0.0
    for k, r in ref.items():
        e = env[:, :, k, :]
        w = r[..., 1] - r[..., 0]
        short = np.maximum(e[..., 0] - r[..., 0], r[..., 1] - e[..., 1])
        mask = w >= 0.01 * w.max(axis=0)
        worst = max(worst, float((short[mask] / w[mask]).max()))
    return worst


def attainable(edge_points: int, refine: int) -> np.ndarray:
    st = make_stepper("dry_friction", K, params=PARAMS, initial={"position": 0.0, "velocity": 1.0},
                      solution="extension", edge_points=edge_points, track=refine > 0,
                      extension_dt=STEP)  # fmt: skip
    every = round(OUT / st.dt)
    sol = simulate(st, T, [parse("sin")], every)
    if refine:
        st.refine([parse("sin")], every, sol.x, rounds=refine)
    return sol.x


@pytest.mark.slow
def test_the_envelope_reaches_the_dense_extremes_within_one_percent(dense):
    assert shortfall(attainable(1, 2), dense) < 0.01


@pytest.mark.slow
def test_the_vertices_alone_miss_them(dense):
    assert shortfall(attainable(0, 0), dense) > 0.02
