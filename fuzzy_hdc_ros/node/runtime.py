"""The device on a node: its publishers, command subscriptions (taken by the tick thread,
:mod:`.commands`), services, diagnostics timer, recorder and tick thread, created together
and destroyed together (``HdcNode`` builds one at start, or at the lifecycle ``configure``
transition, and closes it at ``cleanup``)."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.recording import final_data
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.node import diagnostics, qos
from fuzzy_hdc_ros.node.commands import CommandIntake
from fuzzy_hdc_ros.node.output import Output, open_recorder
from fuzzy_hdc_ros.node.realtime import Scheduling
from fuzzy_hdc_ros.node.ticks import PacingClock, Ticked, TickThread

MESSAGES = {
    topics.FLOAT64: Float64,
    topics.MULTIARRAY: Float64MultiArray,
    topics.STRING: String,
    topics.JOINT_STATE: JointState,
    topics.DIAGNOSTIC_ARRAY: DiagnosticArray,
    topics.CLOCK_TYPE: ClockMsg,
}


class Runtime:
    """Everything of the device on ``node``. Raises InvalidInputError for an invalid
        configuration (nothing is left behind). ``paused``: start with the ticks paused.
        ``name`` and ``hardware_id`` label the diagnostics. ``tick_thread=False``: no tick thread
    (the owner runs :meth:`ticked` in its own :class:`~.ticks.TickThread` and sets
    :attr:`tick_scheduling`). Call :meth:`close` to release."""

    def __init__(
        self,
        node: Node,
        model: ModelSpec,
        values: Mapping[str, Any],
        lock: threading.RLock,
        name: str,
        hardware_id: str,
        paused: bool = False,
        hide: Callable[[list[Any]], None] = lambda subscriptions: None,
        tick_thread: bool = True,
    ) -> None:
        self.node, self.lock, self._hide = node, lock, hide
        self._tick_thread = tick_thread
        #: why ``~/pause`` false cannot resume now ('' when it can): an inactive lifecycle node
        self.resume_refusal: Callable[[], str] = lambda: ""
        self._name, self._hardware_id = name, hardware_id
        self._entities: list[tuple[Callable[[Any], Any], Any]] = []
        self.out: Output | None = None
        self._ticks: TickThread | None = None
        #: what the thread running this device's ticks got (set by whoever starts it)
        self.tick_scheduling: Scheduling | None = None
        self.pacing_clock = PacingClock(node)
        try:
            self.device = dev = Device(model, values, clock=self.pacing_clock.now_ns)
        except Exception:
            self.pacing_clock.close()
            raise
        dev.paused = paused
        self.pacing_clock.on_switch = dev.clock_changed
        try:
            self._wire(dev)
        except Exception:
            self.close()
            raise

    def _keep(self, destroy: Callable[[Any], Any], entity: Any) -> Any:
        self._entities.append((destroy, entity))
        return entity

    def _wire(self, dev: Device) -> None:
        node = self.node
        pubs = {
            c.topic: self._keep(
                node.destroy_publisher,
                node.create_publisher(
                    MESSAGES[c.type],
                    c.topic,
                    qos.output_profile(c.latched),
                    qos_overriding_options=qos.overriding(),
                ),
            )
            for c in dev.outputs
        }
        self.intake = intake = CommandIntake(node, [c.topic for c in dev.inputs], self._record)
        for sub in intake.subscriptions:
            self._keep(node.destroy_subscription, sub)
        self._hide(intake.subscriptions)
        # the recorded QoS of a command topic: its reliable subscription's
        recorded = [(c, i.subscriptions[0]) for c, i in zip(dev.inputs, intake.inputs, strict=True)]
        recorder = open_recorder(dev.cfg, dev.outputs, pubs, recorded)
        log = node.get_logger()
        if recorder is not None and recorder.error:
            log.error(recorder.error + "; the node runs without recording")
            recorder.reported = True
        elif recorder is not None:
            log.info(f"recording to {recorder.path}")
        self.out = out = Output(pubs, recorder)
        for srv_type, name, handler in (
            (Trigger, topics.RESET, self._on_reset),
            (SetBool, topics.PAUSE, self._on_pause),
        ):
            srv = node.create_service(srv_type, name, handler, qos_profile=qos.SERVICE)
            self._keep(node.destroy_service, srv)
        dev.start(out.send, out.send_head, reuse=True)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = float(dev.cfg.values["diagnostics_period"])
        timer = node.create_timer(period, self._on_diagnostics, clock=steady)
        self._keep(node.destroy_timer, timer)
        if self._tick_thread:  # else the owner runs the ticks (hdc_multi's shared thread)
            self._ticks = TickThread([self.ticked()], int(dev.cfg.values["thread_priority"]))
            self.tick_scheduling = self._ticks.scheduling

    def ticked(self) -> Ticked:
        """This device as a tick thread runs it."""
        return Ticked(
            self.device, self.pacing_clock, self.lock, self.intake, self.node.get_logger()
        )

    def _record(self, topic: str, data: bytes, t_ns: int) -> None:
        if self.out is not None:
            self.out.record(topic, data, t_ns)

    # ------------------------------------------------------------------ services
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        with self.lock:
            response.success, response.message = self.device.reset()
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        with self.lock:
            refusal = None if request.data else self.resume_refusal()
            if refusal:
                response.success, response.message = False, refusal
                return response
            response.message = self.device.pause(request.data)
        response.success = True
        return response

    # ------------------------------------------------------------------ diagnostics
    def _on_diagnostics(self) -> None:
        """The report, off the tick path: the values are taken under the device's lock, the
        message is built and serialized outside it, and only its publication takes the lock
        again (the output and the recorder are the tick thread's too)."""
        try:
            with self.lock:
                report = self._report()
            data = serialize_message(diagnostics.array(*report))
            with self.lock:
                if self.out is not None:
                    self.out.send(report[0], (topics.DIAGNOSTICS,), [data])
        except Exception as exc:  # diagnostics must never stop the device
            self.node.get_logger().error(f"diagnostics failed: {exc}", throttle_duration_sec=10.0)

    def _report(self) -> tuple[int, str, str, Any]:
        """(stamp, name, hardware_id, health) of a report (under the lock)."""
        out, dev = self.out, self.device
        rec = out.recorder if out is not None else None
        health = dev.health(rec)
        health.values.update(self.intake.counts())
        sched = self.tick_scheduling
        if sched is not None:
            health.values.update(
                tick_thread_policy=sched.policy, tick_thread_priority=sched.priority
            )
        if rec is not None and rec.error and not rec.reported:
            self.node.get_logger().error(rec.error + "; further messages are dropped")
            rec.reported = True
        return dev.now(), self._name, self._hardware_id, health

    # ------------------------------------------------------------------ release
    def close(self) -> None:
        """Stop the ticks, finalize the bag, destroy every entity (idempotent)."""
        if self._ticks is not None:
            self._ticks.stop()
            self._ticks = None
        self.pacing_clock.close()
        out, self.out = self.out, None
        if out is not None:
            dev = getattr(self, "device", None)
            err = out.close(final_data(dev.stepper) if dev is not None else None)
            if err:
                self.node.get_logger().error(err)
        entities, self._entities = self._entities, []
        for destroy, entity in reversed(entities):
            with contextlib.suppress(Exception):  # a destroyed node took its entities along
                destroy(entity)
