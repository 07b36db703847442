"""``HdcNode``: the ROS 2 wiring of the virtual device (``fuzzy_hdc_ros.device.device.Device``).

It declares the parameters, creates the publishers, subscriptions, services and the
diagnostics timer, forwards every callback to the device under one lock, and publishes (and
records) what the device emits through one :class:`~.output.Output`. Ticks run in their own
thread (:mod:`.ticks`).
"""

from __future__ import annotations

import threading
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.spec import ROS_OWNED, all_specs
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.node import diagnostics
from fuzzy_hdc_ros.node.output import Output, open_recorder
from fuzzy_hdc_ros.node.params import declare_all, declare_model_choice, value_of
from fuzzy_hdc_ros.node.ticks import PacingClock, TickThread

NODE_NAME = "fuzzy_hdc"
QOS = QoSProfile(depth=10)
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
MESSAGES = {
    topics.FLOAT64: Float64,
    topics.MULTIARRAY: Float64MultiArray,
    topics.STRING: String,
    topics.JOINT_STATE: JointState,
    topics.DIAGNOSTIC_ARRAY: DiagnosticArray,
    topics.CLOCK_TYPE: ClockMsg,
}


def default_model() -> str:
    """``hdc`` when registered (it is), else ``dry_friction``."""
    return "hdc" if "hdc" in registry.names() else "dry_friction"


class HdcNode(Node):
    """The device on a ROS graph. Raises InvalidInputError for an invalid start
    configuration. Call :meth:`close` before ``destroy_node``."""

    def __init__(self, node_name: str = NODE_NAME, tick_thread: bool = True, **kwargs: Any) -> None:
        """``tick_thread=False``: the caller runs the ticks (``hdc_multi``'s shared thread)."""
        super().__init__(node_name, **kwargs)
        model = registry.get(declare_model_choice(self, default_model(), tuple(registry.names())))
        values = declare_all(self, all_specs(model))
        self.lock = threading.RLock()
        self.pacing_clock = PacingClock(self)
        self.device = dev = Device(model, values, clock=self.pacing_clock.now_ns)
        self.pacing_clock.on_switch = dev.clock_changed
        pubs = {
            c.topic: self.create_publisher(MESSAGES[c.type], c.topic, LATCHED if c.latched else QOS)
            for c in dev.outputs
        }
        handlers = {
            topics.VALVE_VOLTAGE: self._on_u,
            topics.DISTURBANCE_FORCE: self._on_f,
            topics.POSITION_SETPOINT: self._on_setpoint,  # with controller: pid
        }
        subs = [
            (c, self.create_subscription(Float64, c.topic, handlers[c.topic], QOS, raw=True))
            for c in dev.inputs
        ]
        self._received = {c.topic: s.topic_name for c, s in subs}
        recorder = open_recorder(dev.cfg, dev.outputs, pubs, subs)
        if recorder is not None and recorder.error:
            self.get_logger().error(recorder.error + "; the node runs without recording")
            recorder.reported = True
        elif recorder is not None:
            self.get_logger().info(f"recording to {recorder.path}")
        self.out = Output(pubs, recorder)
        self.create_service(Trigger, topics.RESET, self._on_reset)
        self.create_service(SetBool, topics.PAUSE, self._on_pause)
        dev.start(self.out.send)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = float(dev.cfg.values["diagnostics_period"])
        self.create_timer(period, self._on_diagnostics, clock=steady)
        self._ticks = (
            TickThread(dev, self.pacing_clock, self.lock, self.get_logger().error)
            if tick_thread
            else None
        )

    # ------------------------------------------------------------------ commands
    def _accept(self, topic: str, data: bytes) -> bool:
        """Hand a received command to the device and record it as received."""
        now = self.device.now()
        with self.lock:
            ok = self.device.command(topic, wire.command_value(data), now)
        self.out.record(self._received[topic], bytes(data), now)
        return ok

    # one warning call site per topic: rclpy throttles per call site
    def _on_u(self, data: bytes) -> None:
        if not self._accept(topics.VALVE_VOLTAGE, data):
            self.get_logger().warn(
                "rejected a non-finite valve_voltage command", throttle_duration_sec=1.0
            )

    def _on_f(self, data: bytes) -> None:
        if not self._accept(topics.DISTURBANCE_FORCE, data):
            self.get_logger().warn(
                "rejected a non-finite disturbance_force command", throttle_duration_sec=1.0
            )

    def _on_setpoint(self, data: bytes) -> None:
        if not self._accept(topics.POSITION_SETPOINT, data):
            self.get_logger().warn(
                "rejected a non-finite position_setpoint", throttle_duration_sec=1.0
            )

    # ------------------------------------------------------------------ services
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        with self.lock:
            response.success, response.message = self.device.reset()
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        with self.lock:
            response.message = self.device.pause(request.data)
        response.success = True
        return response

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        # use_sim_time is rclpy's: its TimeSource switches the clock (PacingClock sees it)
        changes = {p.name: value_of(p) for p in params if p.name not in ROS_OWNED}
        with self.lock:
            change = self.device.set_parameters(changes)
        if change.later:
            self.get_logger().info(f"{', '.join(change.later)} will apply at the next ~/reset")
        return SetParametersResult(successful=change.ok, reason=change.reason)

    # ------------------------------------------------------------------ diagnostics
    def _on_diagnostics(self) -> None:
        with self.lock:
            try:
                self._diagnostics()
            except Exception as exc:  # diagnostics must never stop the device
                self.get_logger().error(f"diagnostics failed: {exc}", throttle_duration_sec=10.0)

    def _diagnostics(self) -> None:
        rec, dev = self.out.recorder, self.device
        health = dev.health(rec)
        if rec is not None and rec.error and not rec.reported:
            self.get_logger().error(rec.error + "; further messages are dropped")
            rec.reported = True
        now, name = dev.now(), dev.model.name
        fqn = self.get_fully_qualified_name()  # tells instances (namespaces) apart
        msg = diagnostics.array(now, f"{fqn}: fuzzy {name}", f"fuzzy_hdc_ros/{name}{fqn}", health)
        self.out.send(now, (topics.DIAGNOSTICS,), [serialize_message(msg)])

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """Stop the tick thread and finalize the bag (idempotent); call before destroy_node."""
        if self._ticks is not None:
            self._ticks.stop()
        self.pacing_clock.close()
        err = self.out.close()
        if err:
            self.get_logger().error(err)
