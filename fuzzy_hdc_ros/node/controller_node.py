"""``PositionControllerNode``: the rclpy wiring of ``hdc_position_controller``
(:class:`fuzzy_hdc_ros.device.position_controller.ControllerDevice`).

Subscribes to the device's ``position`` bounds, ``position_setpoint`` and the latched
``model_config``; publishes ``valve_voltage`` (and the tracking error on
``position_error``) once per received position; ``~/reset``, ``~/pause``; a watchdog timer
for stale positions and ``/diagnostics`` (status name and hardware_id: the fully qualified
node name). Every callback goes to the controller under one lock.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from fuzzy_hdc_ros.device.control_spec import controller_specs
from fuzzy_hdc_ros.device.position_controller import ControllerDevice
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.node import diagnostics
from fuzzy_hdc_ros.node.output import fast_publish
from fuzzy_hdc_ros.node.params import declare_specs, value_of
from fuzzy_hdc_ros.node.qos import LATCHED
from fuzzy_hdc_ros.node.qos import OUTPUT as QOS

NODE_NAME = "hdc_position_controller"
#: how often the watchdog looks at the position's age (s, steady clock)
WATCHDOG_S = 0.02
#: the position queue: every position is one control period (its integral and filter
#: steps), so a stall of the process up to this many periods loses none of them
POSITION_QOS = QoSProfile(depth=100)


class PositionControllerNode(Node):
    """The controller on a ROS graph. Raises InvalidInputError for an invalid start
    configuration."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        values = declare_specs(self, controller_specs())
        self.lock = threading.Lock()
        self.controller = ctl = ControllerDevice(values)
        self._pubs = {
            t: self.create_publisher(Float64, t, QOS)
            for t in (topics.VALVE_VOLTAGE, topics.CONTROL_ERROR)
        }
        self._diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, QOS)
        self._publish = {t: fast_publish(p) for t, p in self._pubs.items()}
        self.create_subscription(
            Float64MultiArray, topics.POSITION, self._on_position, POSITION_QOS, raw=True
        )
        self.create_subscription(
            Float64, topics.POSITION_SETPOINT, self._on_setpoint, QOS, raw=True
        )
        self.create_subscription(String, topics.MODEL_CONFIG, self._on_model_config, LATCHED)
        self.create_service(Trigger, topics.RESET, self._on_reset)
        self.create_service(SetBool, topics.PAUSE, self._on_pause)
        ctl.start(self._send)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(WATCHDOG_S, self._on_watchdog, clock=steady)
        period = float(values["diagnostics_period"])
        self.create_timer(period, self._on_diagnostics, clock=steady)

    def _send(self, t_ns: int, names: Any, msgs: list[bytes]) -> None:
        for name, msg in zip(names, msgs, strict=True):
            self._publish[name](msg)

    # ------------------------------------------------------------------ inputs
    def _on_position(self, data: bytes) -> None:
        with self.lock:
            self.controller.position(bytes(data), time.monotonic_ns())

    def _on_setpoint(self, data: bytes) -> None:
        with self.lock:
            ok = self.controller.setpoint(wire.command_value(data), time.monotonic_ns())
        if not ok:
            self.get_logger().warn("rejected a non-finite setpoint", throttle_duration_sec=1.0)

    def _on_model_config(self, msg: String) -> None:
        with self.lock:
            self.controller.model_config(msg.data)

    def _on_watchdog(self) -> None:
        with self.lock:
            self.controller.watchdog(time.monotonic_ns())

    # ------------------------------------------------------------------ services
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        with self.lock:
            response.success, response.message = self.controller.reset()
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        with self.lock:
            response.message = self.controller.pause(request.data, time.monotonic_ns())
        response.success = True
        return response

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        changes = {p.name: value_of(p) for p in params if p.name != "use_sim_time"}
        with self.lock:
            change = self.controller.set_parameters(changes)
        return SetParametersResult(successful=change.ok, reason=change.reason)

    # ------------------------------------------------------------------ diagnostics
    def _on_diagnostics(self) -> None:
        try:
            with self.lock:
                health = self.controller.health(time.monotonic_ns())
            name = self.get_fully_qualified_name()
            msg = diagnostics.array(
                self.get_clock().now().nanoseconds, f"{name}: position controller", name, health
            )
            self._diag.publish(msg)
        except Exception as exc:  # diagnostics must never stop the controller
            self.get_logger().error(f"diagnostics failed: {exc}", throttle_duration_sec=10.0)
