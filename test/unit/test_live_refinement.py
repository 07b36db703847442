"""Live refinement of the attainable set: the samples it adds are true trajectories from the
start, and the same inputs in the same calls give the same samples and bits."""

from __future__ import annotations

import time

import numpy as np

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble
from fuzzy_hdc_ros.solver.extension import ExtensionStepper
from fuzzy_hdc_ros.solver.live_refinement import STEPS

MODEL = registry.get("hdc")
FUZZY = {"viscous_friction": (117.6, 142.4, 218.2, 276.8),
         "bulk_modulus": (0.8e9, 0.95e9, 1.05e9, 1.2e9),
         "disturbance_spread": (-400.0, -150.0, 150.0, 400.0)}  # fmt: skip
SUBSTEPS = 10


def command(i: int) -> list[float]:
    return [0.4 * np.sin(2 * np.pi * 2.0 * i * 1e-3), 50.0]


def run(ticks: int, slow_worker: bool = False) -> ExtensionStepper:
    params = MODEL.make_params(FUZZY)
    init = {"position": 0.1, "velocity": 0.0, "pressure_a": 1318361.1, "pressure_b": 2504886.1}
    st = ExtensionStepper(MODEL, params, init, 1e-4, 4, edge_points=0, refine_live=200,
                          refine_batch=16, threads=1)  # fmt: skip
    st.live.first, st.live.min_delay = 200, 300
    for i in range(ticks):
        if slow_worker and st.live.active is not None:
            time.sleep(0.002)  # the tick thread is late; the worker gets ahead
        assert st.advance_held(SUBSTEPS, command(i)) is None
    return st


def test_refined_samples_are_trajectories_from_the_start():
    """Every added sample's state equals that of the same point run alone from t0 over the
    same calls: the catch-up loses nothing and the sample joins at the right step."""
    st = run(1500)
    assert st.live.rounds >= 3 and st.live.added > 0
    refined = np.flatnonzero(st.design.kind == sampling.REFINED)
    assert len(refined) == st.live.added
    d = st.design
    alone = sampling.Design(d.levels, d.lo, d.hi, d.n_inputs, d.level[refined], d.unit[refined],
                            np.zeros(len(refined), np.int8), d.kind[refined])  # fmt: skip
    ens = st._ensemble(alone, threads=1)
    assert isinstance(ens, Ensemble)
    for i in range(1500):
        ens.run(ens.inputs(SUBSTEPS, 0.0, held=command(i)), SUBSTEPS)
    np.testing.assert_array_equal(ens.x, st.sample_states()[:, refined])
    # added points lie on the box's edges and faces around the holders: one unit step away
    steps = {round(s, 12) for s in STEPS}
    for u in d.unit[refined]:
        frac = {round(float(v % 1), 12) for v in u if 0 < v < 1}
        assert frac <= {round(k * s, 12) for s in steps for k in range(1, 16)}


def test_the_same_calls_give_the_same_samples_and_bits_whatever_the_worker_does():
    a, b = run(1200), run(1200, slow_worker=True)
    np.testing.assert_array_equal(a.design.unit, b.design.unit)
    np.testing.assert_array_equal(a.sample_states(), b.sample_states())
    np.testing.assert_array_equal(a.x, b.x)
    a.close()
    b.close()


def test_refinement_stops_at_its_budget_and_at_a_live_parameter_change():
    st = run(1500)
    assert st.live.added <= 200
    new = ExtensionStepper(MODEL, MODEL.make_params(FUZZY), {"position": 0.1}, 1e-4, 4,
                           edge_points=0, refine_live=200)  # fmt: skip
    new.continue_from(st)
    assert new.design.size == st.design.size and st.live.stopped and new.live.stopped
    np.testing.assert_array_equal(new.sample_states(), st.sample_states())
    st.close()
    new.close()
