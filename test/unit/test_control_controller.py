"""``hdc_position_controller`` without ROS (ControllerDevice): one U per position message,
stale positions, pause and reset, the control period from model_config, parameter checks.
Emitted messages are decoded with rosbags' CDR reader."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from fuzzy_hdc_ros.device.position_controller import ControllerDevice
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics, wire

TS = get_typestore(Stores.ROS2_JAZZY)
MS = 1_000_000


def _bounds(y: float, k: int = 3, half: float = 0.0) -> bytes:
    cuts = np.array([[y - half * (1 - r), y + half * (1 - r)] for r in np.linspace(0, 1, k)])
    return wire.bounds_prefix(k) + cuts.tobytes()


class Sink:
    def __init__(self) -> None:
        self.got: list[tuple[str, float]] = []

    def __call__(self, t_ns, names, msgs) -> None:
        for n, m in zip(names, msgs, strict=True):
            self.got.append((n, TS.deserialize_cdr(m, topics.FLOAT64).data))

    def values(self, topic: str = topics.VALVE_VOLTAGE) -> list[float]:
        return [v for n, v in self.got if n == topic]


def _controller(**values) -> tuple[ControllerDevice, Sink]:
    c = ControllerDevice({"position_rate_hz": 1000.0, **values})
    sink = Sink()
    c.start(sink)
    return c, sink


def test_one_u_and_one_error_per_position_message():
    c, sink = _controller(kp=40.0, ki=10.0)
    c.setpoint(0.12, 0)
    u = c.position(_bounds(0.1), 1 * MS)
    assert u == pytest.approx(40.0 * 0.02 + 10.0 * 1e-3 * 0.02)
    assert sink.values() == [u] and sink.values(topics.CONTROL_ERROR) == [pytest.approx(0.02)]
    c.position(_bounds(0.11), 2 * MS)
    assert len(sink.values()) == 2 and c.t == pytest.approx(2e-3)


def test_feedback_of_a_bound_uses_the_cut_at_the_level():
    c, _ = _controller(kp=10.0, feedback="lower", feedback_level=0.0)
    c.setpoint(0.1, 0)
    u = c.position(_bounds(0.1, k=5, half=0.004), MS)
    assert u == pytest.approx(10.0 * 0.004)  # support lower bound 0.096


def test_no_setpoint_no_output_but_zero_u():
    c, sink = _controller()
    assert c.position(_bounds(0.1), MS) == 0.0 and sink.values() == [0.0]
    assert math.isnan(sink.values(topics.CONTROL_ERROR)[0])
    assert c.health(MS).message == "no setpoint: U = 0"


def test_stale_position_gives_u_zero_and_holds_the_integral():
    c, sink = _controller(ki=100.0, stale_timeout=0.05)
    assert not c.watchdog(10**9)  # nothing received yet: nothing to stop, nothing sent
    c.setpoint(0.12, 0)
    c.position(_bounds(0.1), 0)
    held = c.loop.controller.integral
    assert not c.watchdog(40 * MS)
    assert c.watchdog(60 * MS) and c.watchdog(80 * MS)
    assert sink.values()[-2:] == [0.0, 0.0] and c.loop.controller.integral == held
    h = c.health(80 * MS)
    assert h.level == 1 and h.values["stale"] and h.values["position_age_s"] == pytest.approx(0.08)
    assert c.position(_bounds(0.1), 81 * MS) != 0.0  # fresh again


def test_pause_and_reset():
    c, sink = _controller(ki=100.0)
    c.setpoint(0.12, 0)
    c.position(_bounds(0.1), MS)
    assert c.pause(True, 2 * MS).startswith("paused") and sink.values()[-1] == 0.0
    n = len(sink.got)
    assert c.position(_bounds(0.1), 3 * MS) is None and len(sink.got) == n
    c.pause(False, 4 * MS)
    assert c.position(_bounds(0.1), 5 * MS) > 0.8  # control goes on, integral kept
    ok, _ = c.reset()
    assert ok and c.loop.controller.integral == 0.0 and c.t == 0.0
    assert c.position(_bounds(0.1), 6 * MS) == 0.0  # the received setpoint is forgotten


def test_period_from_model_config_when_rate_is_zero():
    c, sink = _controller(position_rate_hz=0.0, ki=1.0)
    c.setpoint(0.12, 0)
    assert c.position(_bounds(0.1), MS) is None and c.waiting == 1 and not sink.got
    assert c.health(MS).level == 1
    c.model_config(json.dumps({"tick_period": 0.002, "publish_every": 5}))
    assert c.period == pytest.approx(0.01) and c.loop.controller.period == pytest.approx(0.01)
    c.model_config("{not json")  # ignored
    c.position(_bounds(0.1), 2 * MS)
    assert c.loop.controller.integral == pytest.approx(1.0 * 0.01 * 0.02)


def test_malformed_positions_are_counted_not_used():
    c, sink = _controller()
    c.setpoint(0.12, 0)
    bad = [b"\x00\x01\x00\x00", wire.alpha_message(np.linspace(0, 1, 3)), wire.float64(1.0)]
    for data in bad:
        assert c.position(data, MS) is None
    assert c.malformed == 3 and not sink.got


def test_parameters_are_checked_as_a_whole():
    c, _ = _controller()
    assert not c.set_parameters({"kp": -1.0}).ok
    assert not c.set_parameters({"setpoint": "ramp:2"}).ok
    assert "min_setpoint" in c.set_parameters({"min_setpoint": 0.5}).reason
    assert "read-only" in c.set_parameters({"executor": "single_threaded"}).reason
    assert c.set_parameters({"kp": 10.0, "max_valve_voltage": 0.5}).ok
    assert c.loop.controller.gains.kp == 10.0 and c.loop.controller.gains.u_max == 0.5
    c.setpoint(0.2, 0)
    assert c.position(_bounds(0.0), MS) == 0.5  # saturated at the new limit
    assert c.set_parameters({"max_setpoint": 0.1}).ok
    c.setpoint(0.15, 0)
    assert c.loop.setpoint.value == 0.1
    for bad in ({"kp": math.inf}, {"feedback": "mean"}, {"nope": 1.0}):
        with pytest.raises(InvalidInputError):
            ControllerDevice(bad)
