"""Topic names and types of the device (docs/INTERFACE.md): the one place they are written.

Names are relative (namespaces and remaps apply), except the ROS-wide ``/diagnostics`` and
``/clock``. The bounds topics are the model's state names (``position``, ``velocity``,
``pressure_a``, ``pressure_b``): :func:`bounds_topics` gives them for a model.
"""

from __future__ import annotations

from collections.abc import Iterable

#: inputs
VALVE_VOLTAGE = "valve_voltage"
DISTURBANCE_FORCE = "disturbance_force"
#: the position controller's input (hdc_position_controller, and hdc_node with controller:=pid)
POSITION_SETPOINT = "position_setpoint"
#: outputs besides the bounds topics
ALPHA_LEVELS = "alpha_levels"
MODEL_CONFIG = "model_config"
APPLIED_VALVE_VOLTAGE = "applied_valve_voltage"
APPLIED_DISTURBANCE_FORCE = "applied_disturbance_force"
JOINT_STATES = "joint_states"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"
#: the position controller's feedback (the device's bounds topic of state 0) and output
POSITION = "position"
CONTROL_ERROR = "position_error"
#: services (private names of the node)
RESET = "~/reset"
PAUSE = "~/pause"

#: the state names of every model here, in the order of the cylinder's state vector
STATES = ("position", "velocity", "pressure_a", "pressure_b")

#: ROS type names
FLOAT64 = "std_msgs/msg/Float64"
MULTIARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
JOINT_STATE = "sensor_msgs/msg/JointState"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


def bounds_topics(state_names: Iterable[str]) -> tuple[str, ...]:
    """The bounds topics of a model: one per state, named like the state."""
    return tuple(state_names)


def last_name(name: str) -> str:
    """The last component of a (possibly namespaced or remapped) topic name."""
    return name.rstrip("/").rsplit("/", 1)[-1]
