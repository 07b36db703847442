"""Wraps rclpy's serialization, the bag layer's only use of rclpy: message objects to CDR bytes
and back.

Everything else in :mod:`fuzzy_hdc_ros.bag` handles serialized bytes and needs no ROS graph.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fuzzy_hdc_ros.bag import msgdefs


def serialize(msg: Any) -> bytes:
    """CDR bytes of an rclpy message object."""
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def deserializer(type_name: str) -> Callable[[bytes], Any]:
    """A function from CDR bytes to a message object of ``type_name``; TypeNotFoundError
    when the type is not installed."""
    from rclpy.serialization import deserialize_message

    cls = msgdefs.import_type(type_name)
    return lambda data: deserialize_message(data, cls)
