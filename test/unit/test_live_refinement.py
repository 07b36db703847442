"""Live refinement of the attainable set: the samples it adds are true trajectories from the
start, and the same inputs in the same calls give the same samples and bits."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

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


@pytest.mark.parametrize("tier", [0, 1])
def test_absorbed_samples_run_on_as_a_design_built_with_them_from_the_start(tier):
    """Samples taken into a running stepper: its envelopes are then those of all samples
    (and of the half design), their parameter rows those of a fresh packing, and every later
    step gives the bits of a stepper that ran the combined design from t0."""
    params = MODEL.make_params(FUZZY)
    init = {"position": 0.1, "velocity": 0.0, "pressure_a": 1318361.1, "pressure_b": 2504886.1}
    st = ExtensionStepper(MODEL, params, init, 1e-4, 4, edge_points=0, threads=1)
    d0 = st.design
    lv, unit = sampling.neighbours(d0, np.arange(0, d0.size, 5), 0.25, 40)
    cand = st._candidates(lv, unit)
    ens = st._ensemble(cand, threads=1)
    for i in range(50):
        assert st.advance_held(SUBSTEPS, command(i)) is None
        ens.run(ens.inputs(SUBSTEPS, 0.0, held=command(i)), SUBSTEPS)
    kept = np.arange(0, cand.size, 3)
    st._absorb(cand, ens, kept, tier)
    d, x = st.design, st.sample_states()
    assert d.size == d0.size + len(kept) and np.all(np.diff(d.level) >= 0)
    np.testing.assert_array_equal(st.x, sampling.envelope(x, d.level, len(d.levels)))
    half = d.tier == 0
    assert half.sum() == d0.size + (len(kept) if tier == 0 else 0)
    np.testing.assert_array_equal(
        st.x_half, sampling.envelope(x[:, half], d.level[half], len(d.levels))
    )
    fresh = ExtensionStepper(MODEL, params, init, 1e-4, 4, edge_points=0, threads=1)
    fresh.design = d
    fresh._ens = fresh._ensemble(d, threads=1)
    fresh.holds = np.zeros(d.size, np.int64)
    fresh._backup = np.empty_like(fresh._ens.x)
    np.testing.assert_array_equal(st._ens.problem.p, fresh._ens.problem.p)
    for i in range(80):
        if i >= 50:
            assert st.advance_held(SUBSTEPS, command(i)) is None
        assert fresh.advance_held(SUBSTEPS, command(i)) is None
    np.testing.assert_array_equal(st.sample_states(), fresh.sample_states())
    np.testing.assert_array_equal(st.x, fresh.x)
    np.testing.assert_array_equal(st.x_half, fresh.x_half)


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


def _refine_threads() -> list:
    return [t for t in threading.enumerate() if t.name == "hdc_refine"]


def test_every_round_runs_on_the_one_worker_the_stepper_started_with():
    """Starting a thread on the tick thread takes up to milliseconds: rounds do not."""
    before = set(_refine_threads())
    st = run(0)
    mine = [t for t in _refine_threads() if t not in before]
    assert len(mine) == 1 and mine[0].is_alive()
    seen = set()
    for i in range(1500):
        assert st.advance_held(SUBSTEPS, command(i)) is None
        seen.update(t for t in _refine_threads() if t not in before)
    assert st.live.rounds >= 3 and seen == set(mine)
    st.close()
    mine[0].join(timeout=10)
    assert not mine[0].is_alive() and st.live.worker is None


def test_a_closed_worker_takes_no_round():
    """A round queued on a closed worker would never run, and its finish() would wait."""
    from fuzzy_hdc_ros.solver.live_refinement import History, Round, Worker

    worker = Worker()
    worker.close()
    with pytest.raises(RuntimeError, match="closed"):
        Round(lambda: None, History(2), 0, worker)


def test_a_round_that_fails_on_the_worker_ends_the_refinement_not_the_run(monkeypatch):
    st = run(0)

    def broken(*args, **kwargs):
        raise MemoryError("no room for the candidates")

    monkeypatch.setattr(st, "_candidates", broken)
    for i in range(1500):
        assert st.advance_held(SUBSTEPS, command(i)) is None
    assert st.live.added == 0 and st.live.rounds == 1
    assert st.live.stopped == "a round failed: MemoryError('no room for the candidates')"
    assert st.live.worker is None and np.all(np.isfinite(st.x))
    st.close()
