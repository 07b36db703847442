"""The test kit (``fuzzy_hdc_ros.testing``): lock-stepped ``advance`` of one device with one
user node attached (the P controller of examples/hdc_p_controller), in this process, as a
user's pytest runs it (``make bench WORKLOAD=kit``)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tools.bench.registry import Row, Workload, at_least

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hdc_p_controller"
RATE = 1000.0
#: model seconds per measured run, and runs (the fastest is reported: the machine is shared)
SECONDS, RUNS = 2.0, 3


def _runs(params_file: str) -> tuple[float, float]:
    """(ticks per wall second, CPU of this process per tick in us), each the best run."""
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.testing.hdc_device import HdcDevice
    from fuzzy_hdc_ros.testing.lockstep import World

    if str(EXAMPLE) not in sys.path:
        sys.path.insert(0, str(EXAMPLE))
    from hdc_p_controller.controller import PController

    rates, cpus = [], []
    for _ in range(RUNS):
        world = World("bench_kit")
        try:
            dev = HdcDevice(world, params_file, {"rate_hz": RATE})
            params = [Parameter("setpoint", value=0.13)]
            dev.add_node(PController(namespace=dev.namespace, parameter_overrides=params))
            dev.advance(0.1)  # warm-up
            w0, c0 = time.perf_counter(), time.process_time()
            ticks = dev.advance(SECONDS)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        finally:
            world.close()
        rates.append(ticks / wall)
        cpus.append(cpu / ticks * 1e6)
    return max(rates), min(cpus)


def rows() -> list[Row]:
    cmd = "make bench WORKLOAD=kit"
    gh_rate, gh_cpu = _runs("config/hdc.yaml")
    ext_rate, ext_cpu = _runs("config/hdc_uncertain.yaml")
    what = "lock-stepped advance at 1 kHz, one user node (P controller)"
    return [
        Row("kit.gh.rate", f"{what}, config/hdc.yaml (gH)", gh_rate, "ticks/s",
            at_least(500, 27), cmd),
        Row("kit.gh.cpu", "... CPU of the test process per tick", gh_cpu, "us per tick",
            None, cmd),
        Row("kit.extension.rate", f"{what}, config/hdc_uncertain.yaml (attainable set)",
            ext_rate, "ticks/s", None, cmd),
        Row("kit.extension.cpu", "... CPU of the test process per tick", ext_cpu,
            "us per tick", None, cmd),
    ]  # fmt: skip


WORKLOAD = Workload(
    name="kit",
    title="Test kit",
    about=(
        "`dev.advance(2.0)` of the `hdc_device` fixture at 1 kHz with the P controller of "
        "examples/hdc_p_controller attached (docs/TESTING.md), in one process: ticks per "
        "wall second and CPU of that process per tick, the best of three runs after a "
        "0.1 s warm-up."
    ),
    rows=rows,
)
