"""Wire formats of the device's messages, pre-serialized (little-endian CDR).

The node publishes serialized bytes and records the same bytes, so a tick costs one bytes
concatenation per message instead of a message conversion and a second serialization for
the bag. Tests check every layout against ``rclpy.serialization.serialize_message``.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from fuzzy_hdc_ros.interface.cdr import (
    bounds_layout,
    decode_float64,
    encode_float64,
    encode_multiarray,
)

_CDR = b"\x00\x01\x00\x00"
_STAMP = struct.Struct("<iI")
_DOUBLE = struct.Struct("<d")


def bounds_prefix(k: int) -> bytes:
    """The bytes of a bounds message before its 2K doubles (layout of INTERFACE.md).

    Append ``state_i.tobytes()`` (a C-contiguous (K, 2) array: data = state[i].ravel()).
    """
    full = encode_multiarray(bounds_layout(k), np.zeros(2 * k))
    return full[: len(full) - 16 * k]


def alpha_message(levels: np.ndarray) -> bytes:
    """``alpha_levels``: the K levels, ascending; dim[0] ``alpha`` size K stride K."""
    k = len(levels)
    return encode_multiarray((("alpha", k, k),), np.asarray(levels, dtype=float))


#: std_msgs/Float64
float64 = encode_float64


def command_value(data: bytes) -> float:
    """The value of a received std_msgs/Float64 (either byte order); NaN when malformed."""
    v = command_or_none(data)
    return math.nan if v is None else v


def command_or_none(data: bytes) -> float | None:
    """The value of a received std_msgs/Float64 (either byte order); None when the message
    is malformed (not a Float64 in CDR), as opposed to a NaN or inf it may hold."""
    if len(data) >= 12 and data[:2] == b"\x00\x00":  # big-endian CDR
        return struct.unpack_from(">d", data, 4)[0]
    try:
        return decode_float64(data)
    except ValueError:
        return None


def string(text: str) -> bytes:
    """std_msgs/String."""
    raw = text.encode() + b"\x00"
    return _CDR + struct.pack("<I", len(raw)) + raw


def _string(out: bytearray, text: str) -> None:
    while len(out) % 4:
        out.append(0)
    raw = text.encode() + b"\x00"
    out += struct.pack("<I", len(raw)) + raw


class JointStateTemplate:
    """sensor_msgs/JointState with one joint: stamp, position, velocity, effort patched in."""

    def __init__(self, joint: str, frame_id: str = "") -> None:
        out = bytearray(_CDR)
        out += struct.pack("<iI", 0, 0)
        _string(out, frame_id)
        while len(out) % 4:
            out.append(0)
        out += struct.pack("<I", 1)
        _string(out, joint)
        self._offsets = []
        for _ in range(3):  # position, velocity, effort: sequence<double> of length 1
            while len(out) % 4:
                out.append(0)
            out += struct.pack("<I", 1)
            while (len(out) - 4) % 8:
                out.append(0)
            self._offsets.append(len(out))
            out += b"\x00" * 8
        self._buf = out

    @property
    def buffer(self) -> bytearray:
        """The message's one buffer, which :meth:`patch` writes in place."""
        return self._buf

    def patch(self, sec: int, nanosec: int, pos: float, vel: float, eff: float) -> None:
        """Write stamp, position, velocity and effort into :attr:`buffer`."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        o = self._offsets
        _DOUBLE.pack_into(buf, o[0], pos)
        _DOUBLE.pack_into(buf, o[1], vel)
        _DOUBLE.pack_into(buf, o[2], eff)

    def encode(self, sec: int, nanosec: int, pos: float, vel: float, eff: float) -> bytes:
        """The message's bytes (a copy of :attr:`buffer` after :meth:`patch`)."""
        self.patch(sec, nanosec, pos, vel, eff)
        return bytes(self._buf)


def clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _CDR + struct.pack("<iI", sec, nanosec)


def patch_clock(buf: bytearray, sec: int, nanosec: int) -> None:
    """Write the stamp into a rosgraph_msgs/Clock buffer (made from :func:`clock`)."""
    _STAMP.pack_into(buf, 4, sec, nanosec)


def patch_float64(buf: bytearray, value: float) -> None:
    """Write the value into a std_msgs/Float64 buffer (made from :data:`float64`)."""
    _DOUBLE.pack_into(buf, 4, value)


def decode_bounds(data: bytes | memoryview) -> np.ndarray:
    """The ``(K, 2)`` cuts of a received bounds message (layout of INTERFACE.md: dim[0]
    ``alpha`` K stride 2K, dim[1] ``bound`` 2 stride 2); ValueError when it is not one."""
    from fuzzy_hdc_ros.interface.cdr import decode_multiarray

    m = decode_multiarray(data)
    if len(m.dims) != 2 or m.data_offset != 0:
        raise ValueError("not a bounds message: expected dims alpha and bound")
    (la, k, sa), (lb, two, sb) = m.dims
    if (la, lb, two, sa, sb) != ("alpha", "bound", 2, 2 * k, 2) or k < 1 or m.data.size != 2 * k:
        raise ValueError(f"not a bounds message: dims {m.dims}, {m.data.size} values")
    return m.data.reshape(k, 2)
