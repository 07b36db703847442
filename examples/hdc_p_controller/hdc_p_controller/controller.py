"""``PController``: a proportional position controller, an ordinary rclpy node.

It takes the core midpoint of every ``position`` band the cylinder publishes as the
measured position y and answers with the valve voltage U = kp (setpoint - y), clipped to
[-1, 1], on ``valve_voltage``.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray


class PController(Node):
    """Parameters ``setpoint`` (m) and ``kp`` (1/m)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("p_controller", **kwargs)
        self.setpoint = self.declare_parameter("setpoint", 0.13).value
        self.kp = self.declare_parameter("kp", 20.0).value
        self.commands = self.create_publisher(Float64, "valve_voltage", 10)
        self.create_subscription(Float64MultiArray, "position", self.on_position, 10)

    def on_position(self, msg: Float64MultiArray) -> None:
        # rows of [lower, upper] bounds from alpha = 0 to alpha = 1: the core comes last
        y = 0.5 * (msg.data[-2] + msg.data[-1])
        u = self.kp * (self.setpoint - y)
        self.commands.publish(Float64(data=max(-1.0, min(1.0, u))))


def main() -> None:
    rclpy.init(args=sys.argv)
    node = PController()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
