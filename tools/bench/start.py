"""Cold and warm start: ``hdc_node`` process start to its first state message, and a short
``fuzzy-hdc simulate``, with an empty JIT cache and after ``fuzzy-hdc warmup`` filled it."""

from __future__ import annotations

import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from tools.bench.node import _cpu_s, stop
from tools.bench.registry import Row, Workload, at_most

#: bound of one start (s): a cold start on a loaded 2-core machine took up to 80 s
LIMIT = 300.0
#: warm node starts per run (medians are reported)
WARM_RUNS = 5
SIMULATE = [
    "simulate",
    "--model",
    "dry_friction",
    "-K",
    "11",
    "--dt",
    "1e-5",
    "--t-end",
    "0.01",
    "-q",
]


def _env(cache: str) -> dict[str, str]:
    root = str(Path(__file__).resolve().parents[2])
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(
        NUMBA_CACHE_DIR=cache,
        ROS_DOMAIN_ID=str(random.randint(1, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=root + os.pathsep + env.get("PYTHONPATH", ""),
    )
    return env


def _cli(args: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    code = "import sys; from fuzzy_hdc_ros.cli.main import main; sys.exit(main())"
    subprocess.run(
        [sys.executable, "-c", code, *args], env=env, check=True, capture_output=True,
        timeout=LIMIT, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    return time.perf_counter() - t0


def node_first_state(env: dict[str, str]) -> tuple[float, float]:
    """Seconds from starting ``hdc_node`` (model hdc, defaults) to its first ``position``,
    wall clock and the node process's CPU time (less sensitive to a loaded machine)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"bench_start_{random.randrange(1 << 16)}", context=ctx)
    got: list[Any] = []
    node.create_subscription(Float64MultiArray, "/start/position", got.append, 10)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args", "-r", "__ns:=/start"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        while not got and time.perf_counter() - t0 < LIMIT and proc.poll() is None:
            executor.spin_once(timeout_sec=0.01)
        elapsed = time.perf_counter() - t0
        if not got:
            raise RuntimeError(f"hdc_node sent no state in {LIMIT:g} s")
        return elapsed, _cpu_s(proc.pid)
    finally:
        stop([proc], timeout=60)
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def rows() -> list[Row]:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_jit_") as tmp:
        node_cold = node_first_state(_env(str(Path(tmp) / "node")))
        sim_cold = _cli(SIMULATE, _env(str(Path(tmp) / "sim")))
        warm_env = _env(str(Path(tmp) / "warm"))
        warmup = _cli(["warmup"], warm_env)
        node_warm = [node_first_state(warm_env) for _ in range(WARM_RUNS)]
        sim_warm = _cli(SIMULATE, warm_env)
    wall = [w for w, _ in node_warm]
    cpu = [c for _, c in node_warm]
    return [
        Row(
            "start.node.cold",
            "`hdc_node` start to its first state, empty JIT cache",
            node_cold[0],
            "s",
            at_most(30.0, 26),
        ),
        Row(
            "start.node.warm",
            f"the same after `fuzzy-hdc warmup` (as after an install), median of {WARM_RUNS}",
            statistics.median(wall),
            "s",
            at_most(0.7, 29),
        ),
        Row("start.node.warm.fastest", "the same, fastest", min(wall), "s"),
        Row(
            "start.node.cold.cpu",
            "CPU time of the node process to its first state, empty JIT cache",
            node_cold[1],
            "s",
        ),
        Row(
            "start.node.warm.cpu",
            f"the same after `fuzzy-hdc warmup`, median of {WARM_RUNS}",
            statistics.median(cpu),
            "s",
        ),
        Row(
            "start.simulate.cold",
            "`fuzzy-hdc simulate` (dry friction, K = 11, 1000 steps), empty JIT cache",
            sim_cold,
            "s",
        ),
        Row("start.simulate.warm", "the same after `fuzzy-hdc warmup`", sim_warm, "s"),
        Row("start.warmup", "`fuzzy-hdc warmup`, empty JIT cache", warmup, "s"),
    ]


WORKLOAD = Workload(
    name="start",
    title="First start",
    about="Wall time from starting `hdc_node` (model `hdc`, defaults) to its first "
    "`position` message, and of a short `fuzzy-hdc simulate`, each with an empty JIT cache "
    "(a fresh `NUMBA_CACHE_DIR`) and after `fuzzy-hdc warmup` filled that cache, which is "
    "what a start after `pip install .` or `colcon build` loads (both compile the kernels "
    f"into the installed package). The warm node start runs {WARM_RUNS} times (medians); the "
    "node process's CPU time to its first state is less sensitive to other load than its "
    "wall time.",
    rows=rows,
)
