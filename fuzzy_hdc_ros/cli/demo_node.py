"""The demo's own ``hdc_node``: on a ROS domain no other graph of this machine uses, told
apart from any other node by a token in its ``model_config``, with its log passed through
and its last error kept for a one-line failure.

A ``position`` message proves nothing about whose node is up (another graph may publish
one); the node's latched ``model_config`` carries its parameters, and ``hardware_id`` holds
the token, so the wait ends with this process's node only.
"""

from __future__ import annotations

import collections
import json
import os
import random
import secrets
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from fuzzy_hdc_ros.errors import FuzzyHdcError

#: domain ids tried for the demo's graph (ROS 2's safe range on Linux; 0 is the usual default)
DOMAINS = range(1, 102)
#: how many random domains are probed before giving up, and how long each is watched (s)
DOMAIN_TRIES, PROBE_S = 8, 1.2
#: seconds between two "still waiting" lines while the node starts
PROGRESS_EVERY = 15.0
#: seconds the node may take to stop after SIGTERM (it closes its bag)
STOP_TIMEOUT = 30.0
#: node log lines kept for the failure message
KEPT_LINES = 40


class DemoError(FuzzyHdcError):
    """The demo cannot go on: one line with the cause (exit code 2)."""


def free_domain(avoid: Sequence[int] = (), log: Callable[[str], None] = print) -> int:
    """A domain id on which no participant of this machine shows up within PROBE_S s;
    sets ``ROS_DOMAIN_ID`` and localhost discovery in ``os.environ`` (for the child processes
    and the demo's own contexts). DemoError when DOMAIN_TRIES random ones are all taken."""
    from fuzzy_hdc_ros.cli.ros_graph import ros_context

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)  # the demo's graph has no peers elsewhere
    candidates = [d for d in DOMAINS if d not in avoid]
    tried = random.sample(candidates, min(DOMAIN_TRIES, len(candidates)))
    for domain in tried:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        with ros_context("fuzzy_hdc_demo_probe") as (ctx, node):
            if not _others(ctx, node):
                return domain
        log(f"demo: ROS domain {domain} is in use by another graph; trying another")
    raise DemoError(f"no free ROS domain among {sorted(tried)} (other graphs use them all)")


def _others(ctx: Any, node: Any) -> list[tuple[str, str]]:
    """The nodes other than ``node`` seen on its domain within PROBE_S s."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    own = (node.get_name(), node.get_namespace())
    end = time.monotonic() + PROBE_S
    seen: list[tuple[str, str]] = []
    try:
        while time.monotonic() < end and not seen:
            ex.spin_once(timeout_sec=0.1)
            seen = [n for n in node.get_node_names_and_namespaces() if n != own]
    finally:
        ex.shutdown(timeout_sec=0.5)
    return seen


class DemoNode:
    """``hdc_node`` in a child process with ``args`` (ROS arguments after ``--ros-args``) and
    ``hardware_id`` set to a fresh token; its stderr is echoed and its last lines kept."""

    def __init__(self, ros_args: Sequence[str]) -> None:
        self.token = f"fuzzy_hdc_demo_{secrets.token_hex(6)}"
        cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args", *ros_args]
        cmd += ["-p", f"hardware_id:={self.token}"]
        self.lines: collections.deque[str] = collections.deque(maxlen=KEPT_LINES)
        self.proc = subprocess.Popen(
            cmd, stderr=subprocess.PIPE, text=True, errors="replace", bufsize=1
        )
        self._echo = threading.Thread(target=self._pass_on, name="demo_node_log", daemon=True)
        self._echo.start()

    def _pass_on(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))
            sys.stderr.write(line)
            sys.stderr.flush()

    def cause(self) -> str:
        """The node's last error line (``hdc_node: error: ...``), else its last line."""
        self._echo.join(timeout=2.0)
        for line in reversed(self.lines):
            if "error" in line.lower():
                return line.strip()
        return self.lines[-1].strip() if self.lines else "no output"

    def exited(self) -> str | None:
        """Why the node is gone (None while it runs)."""
        rc = self.proc.poll()
        return None if rc is None else f"hdc_node exited with code {rc} ({self.cause()})"

    def wait_started(self, timeout: float, log: Callable[[str], None] = print) -> None:
        """Spin until this node's ``model_config`` (the token) and then a ``position``
        message arrive; DemoError when the node exits or ``timeout`` s pass first."""
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray, String

        from fuzzy_hdc_ros.cli.ros_graph import ros_context
        from fuzzy_hdc_ros.interface.topics import MODEL_CONFIG, POSITION

        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)  # fmt: skip
        ours: list[bool] = []
        states: list[Any] = []

        def config(msg: Any) -> None:
            if _token(msg.data) == self.token:
                ours.append(True)
                states.clear()  # the states that count come after our node's start

        t0 = time.monotonic()
        with ros_context("fuzzy_hdc_demo_wait") as (ctx, node):
            node.create_subscription(String, MODEL_CONFIG, config, latched)
            node.create_subscription(Float64MultiArray, POSITION, states.append, 10)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            said = t0
            try:
                while not (ours and states):
                    if (why := self.exited()) is not None:
                        raise DemoError(why)
                    now = time.monotonic()
                    if now - t0 > timeout:
                        raise DemoError(
                            f"hdc_node did not start within {timeout:g} s (--start-timeout)"
                        )
                    if now - said >= PROGRESS_EVERY:
                        said = now
                        log(f"demo: waiting for hdc_node to start ({now - t0:.0f} s) ...")
                    ex.spin_once(timeout_sec=0.1)
            finally:
                ex.shutdown(timeout_sec=0.5)

    def stop(self) -> int:
        """SIGTERM (the node closes its bag and exits 0, as on SIGINT; a node still
        importing ends without a traceback), then wait; killed after STOP_TIMEOUT s.
        Returns the exit code (DemoError when it had to be killed)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise DemoError(
                    f"hdc_node did not stop within {STOP_TIMEOUT:g} s of SIGTERM (killed)"
                ) from None
        self._echo.join(timeout=2.0)
        return int(self.proc.returncode)


def _token(text: str) -> str | None:
    """The ``hardware_id`` parameter of a ``model_config`` JSON text (None if absent)."""
    try:
        value = json.loads(text).get("parameters", {}).get("hardware_id")
    except (ValueError, AttributeError):
        return None
    return value if isinstance(value, str) else None
