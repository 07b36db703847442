"""One virtual cylinder of a test: ``HdcNode`` without its tick thread, ticked by the test's
lock-stepped graph (:class:`~.lockstep.World`), with the state it published kept as
:class:`~.bands.History`. The ``hdc_device`` fixture (:mod:`.plugin`) makes these."""

from __future__ import annotations

import dataclasses
import json
import math
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from fuzzy_hdc_ros.testing.bands import Band, History
from fuzzy_hdc_ros.testing.lockstep import World

#: published states a device keeps (the oldest go first): 1000 s of model time at 1 kHz
HISTORY = 1_000_000
#: parameters the kit sets itself: the clock is the test's
REFUSED = {
    "use_sim_time": "the device always runs on the test's sim time",
    "publish_clock": "the test's graph is the time source, not the device",
    "lifecycle": "the kit starts the device at once (a lifecycle node waits to be configured)",
}


def _lock_step_node(**kwargs: Any) -> Any:
    """An ``HdcNode`` whose publishers' QoS event handlers (rclpy's defaults: a warning for
    an incompatible subscriber) are not handed to the executor: they are most of the node's
    waitables, which rclpy's Python executor adds to every wait, several per tick here."""
    from fuzzy_hdc_ros.node.node import HdcNode

    class LockStepHdcNode(HdcNode):
        _shown: tuple[int, list[Any]] = (-1, [])

        @property
        def waitables(self) -> Any:
            every = list(HdcNode.waitables.fget(self))
            if len(every) != self._shown[0]:  # publishers came or went
                hidden = {id(h) for p in self.publishers for h in p.event_handlers}
                self._shown = (len(every), [w for w in every if id(w) not in hidden])
            return iter(self._shown[1])

    return LockStepHdcNode(**kwargs)


def resolve_params_file(path: str | Path, test_dir: Path | None = None) -> Path:
    """``path`` as given (absolute or from the working directory), else next to the test
    file, else a file of this package (``config/hdc_uncertain.yaml``); FileNotFoundError
    naming every place looked in."""
    from fuzzy_hdc_ros.resources import share_dir

    given = Path(path)
    places = [given]
    if not given.is_absolute():
        if test_dir is not None:
            places.append(test_dir / given)
        places.append(share_dir() / given)
    for p in places:
        if p.is_file():
            return p.resolve()
    raise FileNotFoundError(
        f"params file {path} not found (looked for {', '.join(str(p) for p in places)})"
    )


class HdcDevice:
    """The device in ``world``'s namespace :attr:`namespace` (see :func:`.plugin.hdc_device`).

    ``params_file`` (a ROS params file, ``/**:`` keys) and then ``parameters`` (names of
    docs/INTERFACE.md) configure it; InvalidInputError (one line) for a configuration that
    does not start, ValueError for what the kit sets itself.
    """

    def __init__(
        self,
        world: World,
        params_file: str | Path | None = None,
        parameters: dict[str, Any] | None = None,
        test_dir: Path | None = None,
    ) -> None:
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.device.params_file import unmatched

        parameters = dict(parameters or {})
        for name, why in REFUSED.items():
            if name in parameters:
                raise ValueError(f"hdc_device: {name} cannot be set: {why}")
        self.world = world
        self.namespace = world.namespace()
        cli: list[str] = []
        if params_file is not None:
            path = resolve_params_file(params_file, test_dir)
            cli = ["--ros-args", "--params-file", str(path)]
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        overrides.append(Parameter("use_sim_time", value=True))
        self.node = node = _lock_step_node(
            namespace=self.namespace,
            context=world.context,
            tick_thread=False,
            cli_args=cli,
            parameter_overrides=overrides,
        )
        try:
            if params_file is not None:
                keys = unmatched(path, node.get_fully_qualified_name())
                if keys is not None:
                    raise ValueError(
                        f"params file {path} has no entry for {node.get_fully_qualified_name()} "
                        f"(its keys: {', '.join(keys)}): key it '/**:'"
                    )
            for name in ("publish_clock", "lifecycle"):
                if node.get_parameter(name).value:
                    raise ValueError(f"hdc_device: {name} is set by {params_file}: {REFUSED[name]}")
            self._ticked = node.runtime.ticked()
            self.state_names: tuple[str, ...] = tuple(node.model.state_names)
            self._publish_every = int(self.device.cfg.values["publish_every"])
            self._t: deque[float] = deque(maxlen=HISTORY)
            self._stamps: deque[int] = deque(maxlen=HISTORY)
            self._x: deque[np.ndarray] = deque(maxlen=HISTORY)
            self._levels = np.asarray(self.device.stepper.levels, dtype=float).copy()
            self._advanced = False
            self._commands: dict[str, Any] = {}
            world.add_device(self)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ what a test uses
    @property
    def device(self) -> Any:
        """The running :class:`fuzzy_hdc_ros.device.device.Device` (model, stepper, counters)."""
        return self.node.device

    @property
    def context(self) -> Any:
        """The rclpy context of the graph (rclpy's default one)."""
        return self.world.context

    @property
    def time(self) -> float:
        """The model time (s): 0 at the start, one tick period more per tick."""
        return float(self.device.stepper.t)

    @property
    def fault(self) -> str | None:
        """The device's fault (a divergence), None while it runs."""
        return self.device.fault

    def add_node(self, node: Any) -> Any:
        """Spin the user's ``node`` on the graph's executor from now on (it runs on sim time;
        the fixture destroys it at the end of the test); returns it."""
        self.world.add(node)
        return node

    def advance(self, seconds: float) -> int:
        """Advance the graph ``seconds`` of model time tick by tick (every device of the
        test, every added node); returns this device's ticks run."""
        self._advanced = True
        before = self.device.total_ticks
        self.world.advance(seconds)
        return self.device.total_ticks - before

    def settle(self) -> int:
        """Run the callbacks that are ready now (a message the test published, a latched
        one a node just got) without moving the clock; how many ran."""
        return self.world.settle()

    def command(self, valve_voltage: float, disturbance_force: float | None = None) -> None:
        """Publish a valve voltage (and a disturbance force) to the device: it acts from the
        next tick on (the device holds it, within ``command_timeout``)."""
        from fuzzy_hdc_ros.interface import topics

        self._publish(topics.VALVE_VOLTAGE, valve_voltage)
        if disturbance_force is not None:
            self._publish(topics.DISTURBANCE_FORCE, disturbance_force)

    def _publish(self, topic: str, value: float) -> None:
        from std_msgs.msg import Float64

        pub = self._commands.get(topic)
        if pub is None:
            pub = self._commands[topic] = self.world.node.create_publisher(
                Float64, f"{self.namespace}/{topic}", 10
            )
        pub.publish(Float64(data=float(value)))
        self.world.settle()

    def state(self, name: str) -> Band:
        """The last published state ``name`` (``position``, ``velocity``, ...)."""
        i = self._index(name)
        if not self._x:
            raise LookupError(f"{name}: the device has published no state yet (advance first)")
        return Band(name, self._t[-1], self._stamps[-1], self._levels, self._x[-1][i].copy())

    def history(self, name: str) -> History:
        """Every published state ``name`` since the start (the last :data:`HISTORY`), in
        order."""
        i = self._index(name)
        n, k = len(self._x), len(self._levels)
        bounds = np.array([x[i] for x in self._x]) if n else np.zeros((0, k, 2))
        return History(
            name,
            np.array(self._t, dtype=float),
            np.array(self._stamps, dtype=np.int64),
            self._levels,
            bounds,
        )

    def record(self, path: str | Path) -> Path:
        """Record this device's run (every message it publishes and receives, with the
        re-simulation data) to the MCAP bag ``path`` (overwritten), from its start: call it
        before the first :meth:`advance`. The bag is finalized at the end of the test."""
        from fuzzy_hdc_ros.interface import topics, wire
        from fuzzy_hdc_ros.node.output import open_recorder

        if self._advanced:
            raise RuntimeError("record: call it before the first advance (the bag holds the run)")
        out, dev = self.node.out, self.device
        if out.recorder is not None:
            raise RuntimeError(f"record: the device records to {out.recorder.path} already")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        values = {**dev.cfg.values, "record_path": str(path), "record_overwrite": True}
        cfg = dataclasses.replace(dev.cfg, values=values)
        by_name = {p.topic_name: p for p in self.node.publishers}
        pubs = {c.topic: by_name[self.node.resolve_topic_name(c.topic)] for c in dev.outputs}
        subs = [
            (c, i.subscriptions[0])
            for c, i in zip(dev.inputs, self.node.intake.inputs, strict=True)
        ]
        rec = open_recorder(cfg, dev.outputs, pubs, subs)
        if rec is None or rec.error:
            if rec is not None:
                rec.close()
            raise RuntimeError(rec.error if rec is not None else f"record: cannot record {path}")
        now = dev.now()
        out.recorder = rec
        out.record(pubs[topics.ALPHA_LEVELS].topic_name, wire.alpha_message(self._levels), now)
        desc = wire.string(json.dumps(dev.describe("start")))
        out.record(pubs[topics.MODEL_CONFIG].topic_name, desc, now)
        return path

    # ------------------------------------------------------------------ the graph's calls
    def sync(self, now_ns: int) -> None:
        """A device without a tick schedule (new, resumed or reset) starts it at ``now_ns``."""
        dev = self.device
        if dev.pacer.start_ns is None and not dev.paused:
            self._pass()

    def next_due_ns(self, now_ns: int) -> int:
        """The first instant after ``now_ns`` at which a tick of this device is due (paused
        or held: the next instant of its tick schedule)."""
        p = self.device.pacer
        if p.start_ns is None:  # paused with no schedule: one period on
            return now_ns + max(1, math.ceil(p.period_ns))
        slot = max(p.slots + 1, int((now_ns - p.start_ns) // p.period_ns) + 1)
        n = p.start_ns + math.ceil(slot * p.period_ns)
        while int((n - p.start_ns) // p.period_ns) < slot:
            n += 1
        while n - 1 > now_ns and int((n - 1 - p.start_ns) // p.period_ns) >= slot:
            n -= 1
        return n

    def tick(self, now_ns: int) -> int:
        """Run the tick due at ``now_ns`` (the node's clock shows it); 1, or 0 when the
        device is paused or held."""
        n = self._pass()
        if n > 1:
            raise RuntimeError(
                f"{self.namespace}: {n} ticks at once at {now_ns} ns (lock step lost)"
            )
        if n and self.device.ticks % self._publish_every == 0:
            dev = self.device
            self._t.append(float(dev.stepper.t))
            self._stamps.append(int(now_ns))
            self._x.append(dev.stepper.x.copy())
        return n

    def _pass(self) -> int:
        """What the node's tick thread does in one pass (:class:`~fuzzy_hdc_ros.node.ticks.
        TickThread`): under the lock, the newest commands, then the due ticks."""
        d = self._ticked
        dev, intake = d.device, d.intake
        with d.lock:
            before = dev.fault
            now = dev.now()
            intake.poll(dev, now)
            n = dev.tick(now, lambda: intake.poll(dev, dev.now()))
            if dev.fault is not None and before is None:
                d.log.error(dev.fault)
        return n

    def _index(self, name: str) -> int:
        if name not in self.state_names:
            raise KeyError(f"{name!r} is not a state of the device ({', '.join(self.state_names)})")
        return self.state_names.index(name)

    def close(self) -> None:
        """Finalize the recording and destroy the node (idempotent)."""
        node, self.node = self.node, None
        if node is not None:
            node.close()
            node.destroy_node()
