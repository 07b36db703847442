"""Offline bags without a node: ``simulate -o FILE.mcap`` read back by mcap-ros2-support, and a
device bag whose tick diverged re-simulated into the same fault."""

import numpy as np
from bag_helpers import writer_sink

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.offline.output import read_csv


def test_simulate_output_bag_is_read_back_by_mcap_ros2(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    bag, csv = tmp_path / "off.mcap", tmp_path / "off.csv"
    run = ["simulate", "--model", "dry_friction", "-K", "3", "--dt", "1e-4", "--t-end", "1",
           "--init", "position=-0.1,0,0,0.1", "-q", "-o"]  # fmt: skip
    assert main([*run, str(bag)]) == 0
    assert main([*run, str(csv)]) == 0
    _, table = read_csv(csv)
    got = {"/position": [], "/velocity": [], "/applied_valve_voltage": []}
    for m in read_ros2_messages(str(bag)):
        if m.channel.topic in got:
            got[m.channel.topic].append(m.ros_msg.data)
        if m.channel.topic == "/position":
            assert [d.label for d in m.ros_msg.layout.dim] == ["alpha", "bound"]
            assert [d.size for d in m.ros_msg.layout.dim] == [3, 2]
    np.testing.assert_array_equal(np.array(got["/position"]), table[:, 1:7])
    np.testing.assert_array_equal(np.array(got["/velocity"]), table[:, 7:13])
    np.testing.assert_allclose(got["/applied_valve_voltage"], np.sin(table[:, 0]), atol=1e-12)


def test_a_tick_that_diverged_is_re_simulated_into_the_same_fault(tmp_path, monkeypatch):
    """A tick publishes its applied input before its step, so the bag of a device that
    diverged holds that tick's input and no state. Re-simulation meets the same divergence
    there, holds like the device until its reset, and still reproduces every recorded state.
    The divergence is forced by a non-finite command that got past the checks (patched)."""
    from fuzzy_hdc_ros.bag.writer import BagWriter
    from fuzzy_hdc_ros.device.device import Device
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.offline.resimulate import resimulate

    model = registry.get("dry_friction")
    now = [1_700_000_000_000_000_000]
    bag = tmp_path / "diverged.mcap"
    dev = Device(model, {"rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 3}, clock=lambda: now[0])
    with BagWriter(bag) as w:
        for c in dev.outputs:
            w.add_topic(f"/{c.topic}", c.type)

        dev.start(writer_sink(w))
        dev.command(topics.VALVE_VOLTAGE, 0.7, now[0])
        dev.tick(now[0])
        for i in range(16):
            now[0] += 10_000_000
            if i == 10:
                with monkeypatch.context() as m:
                    m.setattr(dev.u_cmd, "current", lambda t: float("inf"))
                    assert dev.tick(now[0]) == 0
                fault = dev.fault
                assert fault is not None and "not finite" in fault
                assert dev.reset()[0]
                dev.tick(now[0])  # the schedule starts again
            else:
                assert dev.tick(now[0]) == 1
    assert dev.ticks == 5  # since the reset; 10 before the fault
    res = resimulate(bag)
    assert len(res.faults) == 1 and res.faults[0] in fault  # the same time and state
    assert res.ticks == 15 and res.compared == 15 * model.n_states
    assert res.max_abs_diff == 0.0
