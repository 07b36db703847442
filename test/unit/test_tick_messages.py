"""The state messages of a tick (:class:`~fuzzy_hdc_ros.device.outputs.TickMessages`): byte
copies of the stepper's state array, decoded here with rosbags' CDR reader, whether the
stepper keeps one array and writes it in place (the gH method) or hands a new one every
tick (the attainable set), and for an array that is not C-contiguous."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.outputs import TickMessages
from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import hydraulic_force

TS = get_typestore(Stores.ROS2_JAZZY)
HDC = registry.get("hdc")
K = 7


def _messages() -> tuple[TickMessages, configs.Config]:
    cfg = configs.build(HDC, all_specs(HDC), {"alpha_levels": K})
    return TickMessages(cfg, "piston", publish_clock=False), cfg


def _random_state(rng: np.random.Generator) -> np.ndarray:
    """A (4, K, 2) state of nested cuts (lower bounds rising, upper falling with alpha)."""
    mid = rng.normal(size=(HDC.n_states, 1))
    half = np.sort(rng.uniform(0.0, 1.0, size=(HDC.n_states, K)), axis=1)[:, ::-1]
    return np.stack([mid - half, mid + half], axis=-1)


def _check(out: TickMessages, cfg: configs.Config, msgs: list, x: np.ndarray, t_ns: int) -> None:
    assert len(msgs) == len(out.state_topics) == HDC.n_states + 1
    for i in range(HDC.n_states):
        m = TS.deserialize_cdr(bytes(msgs[i]), topics.MULTIARRAY)
        np.testing.assert_array_equal(np.asarray(m.data).reshape(K, 2), x[i])
    js = TS.deserialize_cdr(bytes(msgs[-1]), topics.JOINT_STATE)
    assert js.header.stamp.sec * 1_000_000_000 + js.header.stamp.nanosec == t_ns
    assert js.position[0] == 0.5 * (x[0, -1, 0] + x[0, -1, 1])
    assert js.velocity[0] == 0.5 * (x[1, -1, 0] + x[1, -1, 1])
    assert js.effort[0] == hydraulic_force(cfg.params, x)


def test_the_bounds_are_the_state_written_in_place_tick_after_tick():
    out, cfg = _messages()
    rng = np.random.default_rng(1)
    x = _random_state(rng)
    u = np.array([0.2, 0.0])
    for tick in range(5):  # one array, rewritten in place like the gH stepper's
        np.copyto(x, _random_state(rng))
        t_ns = 1_700_000_000_000_000_000 + tick * 1_000_000
        _check(out, cfg, [bytes(m) for m in out.state(t_ns, x, u)], x, t_ns)


def test_the_bounds_follow_a_new_array_every_tick_and_one_that_is_not_contiguous():
    out, cfg = _messages()
    rng = np.random.default_rng(2)
    u = np.array([0.0, 0.0])
    for tick in range(3):  # a new array each tick, like the attainable set's envelope
        x = _random_state(rng)
        _check(out, cfg, out.state(tick + 1, x, u), x, tick + 1)
    wide = np.zeros((HDC.n_states, K, 4))
    wide[..., ::2] = _random_state(rng)
    x = wide[..., ::2]  # a strided view: every other column of a wider array
    assert not x.flags.c_contiguous
    _check(out, cfg, out.state(7, x, u), x, 7)
    x[0, -1] += 1.0  # written in place: the next tick copies the new values
    _check(out, cfg, out.state(8, x, u), x, 8)


def test_a_state_of_another_layout_is_refused():
    out, _cfg = _messages()
    with pytest.raises(ValueError, match="layout"):
        out.state(1, np.zeros((HDC.n_states, K + 1, 2)), np.zeros(2))
