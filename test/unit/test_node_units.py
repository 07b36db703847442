"""Node building blocks without a ROS graph: parameters, pacing, safety, wire formats."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from fuzzy_hdc_ros.device import config
from fuzzy_hdc_ros.device.commands import CommandInput
from fuzzy_hdc_ros.device.pacing import Pacer
from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import wire
from fuzzy_hdc_ros.models import registry

DF = registry.get("dry_friction")


def _values(**over):
    specs = all_specs(DF)
    vals = {s.name: s.default for s in specs}
    vals.update(over)
    return specs, vals


def test_defaults_build_and_describe_every_parameter():
    specs, vals = _values()
    cfg = config.build(DF, specs, vals)
    assert cfg.k == 11 and cfg.substeps == 1000 and cfg.rule.name == "friction"
    names = {s.name for s in specs}
    for required in (
        "model",
        "alpha_levels",
        "choice",
        "rate_hz",
        "dt",
        "eps",
        "delta",
        "command_timeout",
        "record_path",
        "initial_position",
        "a",
        "mu",
    ):
        assert required in names
    assert all(s.description for s in specs)
    assert cfg.x0[1, -1].tolist() == [1.0, 1.0]  # the paper's v(0) = 1


@pytest.mark.parametrize(
    ("over", "word"),
    [
        ({"rate_hz": 300.0}, "integer"),
        ({"alpha_levels": 1}, "alpha_levels"),
        ({"delta": 1.5}, "delta"),
        ({"choice": "nope"}, "choice"),
        ({"initial_velocity": [1.0, 0.0, 2.0, 3.0]}, "trapezoid"),
        ({"uncertainty_floor_position": -1.0}, "uncertainty_floor_position"),
        ({"eps": math.nan}, "eps"),
    ],
)
def test_invalid_sets_give_the_reason(over, word):
    specs, vals = _values(**over)
    with pytest.raises(InvalidInputError, match=word):
        config.build(DF, specs, vals)


def test_trapezoid_initial_value():
    specs, vals = _values(initial_position=[-0.1, 0.0, 0.0, 0.1])
    cfg = config.build(DF, specs, vals)
    assert cfg.x0[0, 0].tolist() == [-0.1, 0.1] and cfg.x0[0, -1].tolist() == [0.0, 0.0]


def test_pacer_catches_up_bounded_and_drops_a_long_backlog():
    p = Pacer(period_ns=1e6, max_catch_up=5, max_lag=0.1)
    assert p.plan(0) == 0
    assert p.plan(1_000_000) == 1 and p.late == 0
    assert p.plan(4_000_000) == 3 and p.late == 2  # two ticks were late
    assert p.plan(14_000_000) == 5 and p.lag_s == pytest.approx(0.005)
    assert p.plan(14_000_000) == 5 and p.lag_s == 0
    assert p.plan(1_000_000_000) == 1 and p.dropped > 900  # backlog > max_lag: dropped
    assert p.plan(500_000_000) == 0  # a clock jump back re-bases, never a burst
    assert p.plan(501_000_000) == 1


def test_pacer_schedules_wall_clock_times_exactly():
    """At a wall-clock time (ns since 1970, beyond a float's exact integers) the first tick
    is due exactly one period after the start: a float start rounded 128 ns late put it a
    whole period later on a clock that steps by periods."""
    t0 = 1_700_000_000_110_000_000
    assert float(t0) != t0
    for slots in (0, 3):
        p = Pacer(period_ns=1e7, slots=slots)
        assert p.plan(t0) == 0 and p.start_ns == t0 - slots * 10_000_000
        assert p.plan(t0 + 10_000_000 - 1) == 0 and p.plan(t0 + 10_000_000) == 1


def test_command_rejects_clamps_and_times_out():
    c = CommandInput(limit=1.0, timeout=0.5)
    assert c.current(0) == 0.0  # nothing before the first command
    assert not c.accept(math.nan, 0) and not c.accept(math.inf, 0) and c.rejected == 2
    assert c.accept(3.0, 0) and c.value == 1.0 and c.clamped == 1
    assert c.accept(-0.25, 0) and c.current(int(0.4e9)) == -0.25
    assert c.current(int(0.6e9)) == 0.0 and c.timeouts == 1 and c.timed_out
    assert c.accept(0.5, int(10e9)) and c.current(int(1e9)) == 0.5  # clock jumped back
    assert c.current(int(1.4e9)) == 0.5 and c.current(int(1.6e9)) == 0.0


def _same(data: bytes, msg) -> None:
    """Our bytes decode to ``msg`` and have rclpy's length (padding bytes may differ)."""
    from rclpy.serialization import deserialize_message, serialize_message

    assert len(data) == len(serialize_message(msg))
    assert deserialize_message(data, type(msg)) == msg


def test_wire_formats_match_rclpy():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

    k = 5
    x = np.random.default_rng(0).normal(size=(k, 2))
    m = Float64MultiArray(data=x.ravel().tolist())
    m.layout.dim = [
        MultiArrayDimension(label="alpha", size=k, stride=2 * k),
        MultiArrayDimension(label="bound", size=2, stride=2),
    ]
    _same(wire.bounds_prefix(k) + np.ascontiguousarray(x).tobytes(), m)
    _same(wire.float64(0.3), Float64(data=0.3))
    for joint in ("piston", "ab", "a_longer_joint_name"):
        js = JointState(name=[joint], position=[0.1], velocity=[-0.2], effort=[3.0])
        js.header.stamp.sec, js.header.stamp.nanosec = 12, 345
        _same(wire.JointStateTemplate(joint).encode(12, 345, 0.1, -0.2, 3.0), js)
    for text in ("", "a", "ab", "abc", '{"event": "start", "x": "\u00e9"}'):
        _same(wire.string(text), String(data=text))
    c = Clock()
    c.clock.sec, c.clock.nanosec = 7, 999_999_999
    _same(wire.clock(7, 999_999_999), c)


def test_received_commands_decode_in_either_byte_order_and_malformed_is_nan():
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    assert wire.command_value(serialize_message(Float64(data=-0.25))) == -0.25
    assert wire.command_value(b"\x00\x00\x00\x00" + struct.pack(">d", 0.75)) == 0.75
    for bad in (b"", b"\x00\x01\x00\x00\x00", b"\x01\x02\x00\x00" + bytes(8)):
        assert math.isnan(wire.command_value(bad))


def test_parameter_spec_checks_kind_range_and_choices():
    specs = {s.name: s for s in all_specs(DF)}
    assert specs["rate_hz"].check(100) == 100.0 and isinstance(specs["rate_hz"].check(100), float)
    for name, value, word in (
        ("rate_hz", True, "finite number"),
        ("rate_hz", math.inf, "finite number"),
        ("rate_hz", 0.5, "outside"),
        ("alpha_levels", 7.0, "integer"),
        ("alpha_levels", 102, "outside"),
        ("method", "rk4", "one of"),
    ):
        with pytest.raises(InvalidInputError, match=word):
            specs[name].check(value)
    # a model parameter's range is the model's to check (its params dataclass)
    assert specs["delta"].check(1.5) == 1.5
    with pytest.raises(InvalidInputError, match="delta"):
        config.build(DF, *_values(delta=1.5))


def test_output_publishes_and_records_in_one_call():
    from fuzzy_hdc_ros.node.output import Output

    class Handle:
        def __init__(self, box):
            self.publish_raw = box.append

    class Pub:
        def __init__(self, name):
            self.sent: list[bytes] = []
            self.handle = Handle(self.sent)
            self.topic_name = f"/ns/{name}"

    class Rec:
        def __init__(self):
            self.groups, self.single = [], []

        def write_group(self, topics, data, t):
            self.groups.append((topics, list(data), t))

        def write(self, topic, data, t):
            self.single.append((topic, data, t))

        def close(self):
            self.closed = True

        def failure(self):
            return None

    pubs = {"a": Pub("a"), "b": Pub("b")}
    rec = Rec()
    out = Output(pubs, rec)
    out.send(5, ("a", "b", "a"), [b"1", b"2", b"3"])
    out.send(6, ("b",), [b"4"])
    out.record("/ns/cmd", b"5", 7)
    assert pubs["a"].sent == [b"1", b"3"] and pubs["b"].sent == [b"2", b"4"]
    assert rec.groups == [
        (("/ns/a", "/ns/b", "/ns/a"), [b"1", b"2", b"3"], 5),
        (("/ns/b",), [b"4"], 6),
    ]
    assert rec.single == [("/ns/cmd", b"5", 7)]
    # a tick's head is published at once and recorded with its state, as one group; a head
    # without a state (a tick that diverged) is recorded alone before what follows
    rec.groups.clear()
    out.send_head(8, ("a",), [b"6"])
    assert pubs["a"].sent[-1] == b"6" and rec.groups == []
    out.send(8, ("b", "a"), [b"7", b"8"])
    out.send_head(9, ("a",), [b"9"])
    out.record("/ns/cmd", b"10", 10)
    out.send_head(11, ("b",), [b"11"])
    out.close()
    assert pubs["a"].sent[-3:] == [b"6", b"8", b"9"] and pubs["b"].sent[-2:] == [b"7", b"11"]
    assert rec.groups == [
        (("/ns/a", "/ns/b", "/ns/a"), [b"6", b"7", b"8"], 8),
        (("/ns/a",), [b"9"], 9),
        (("/ns/b",), [b"11"], 11),
    ]
    assert rec.single[-1] == ("/ns/cmd", b"10", 10) and rec.closed


def test_initial_state_checked_by_the_model():
    hdc = registry.get("hdc")
    specs = all_specs(hdc)
    vals = {s.name: s.default for s in specs}
    assert config.build(hdc, specs, vals).x0.shape == (4, 11, 2)
    for over, word in (
        ({"initial_position": 0.5}, "outside the stroke"),
        ({"initial_position": [-0.01, 0.0, 0.0, 0.01]}, "outside the stroke"),
        ({"initial_pressure_a": 0.0}, "cavitation"),
        ({"stroke": 0.05}, "outside the stroke"),  # default initial_position 0.1 m
    ):
        with pytest.raises(InvalidInputError, match=word) as info:
            config.build(hdc, specs, {**vals, **over})
        assert str(info.value).startswith("initial state rejected: ")
        assert "\n" not in str(info.value)


def test_joint_effort_is_the_hydraulic_force_for_hdc_and_u_for_dry_friction():
    from fuzzy_hdc_ros.device.effort import effort_function

    hdc = registry.get("hdc")
    specs = all_specs(hdc)
    cfg = config.build(hdc, specs, {s.name: s.default for s in specs})
    x = cfg.x0.copy()
    x[2, -1] = [2.0e6, 2.2e6]
    x[3, -1] = [1.0e6, 1.2e6]
    p = cfg.params
    want = p.piston_area_a * 2.1e6 - p.piston_area_b * 1.1e6
    assert effort_function(hdc, p)(x, np.array([0.3, 0.0])) == pytest.approx(want, rel=1e-12)
    cfg = config.build(DF, *_values())
    assert effort_function(DF, cfg.params)(cfg.x0, np.array([0.7])) == 0.7
