"""``offered_qos_profiles`` as rosbag2 Jazzy stores them: wraps rosbags' ``parse_qos``.

rosbag2 Jazzy (metadata version 9) writes the policies as strings (``keep_last``,
``reliable``, ``transient_local``, ``automatic``); older bags store rmw enum integers, which
rosbags' parser reads too. Durations are ``{sec, nsec}``; "infinite" is ``sec: 9223372036,
nsec: 854775807`` (older bags: ``2147483647 / 4294967295``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from fuzzy_hdc_ros.bag.metadata import dump, load

INFINITE: tuple[int, int] = (9223372036, 854775807)
_INFINITE = {(2147483647, 4294967295), (2147483647, 2147483647), INFINITE}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_POLICIES = ("history", "reliability", "durability", "liveliness")


def is_infinite(duration: tuple[int, int]) -> bool:
    """True for every spelling of an infinite ``(sec, nsec)`` duration rosbag2 has written."""
    return tuple(duration) in _INFINITE


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile, with rosbag2's field names and string policies."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def latched(cls, depth: int = 1) -> QosProfile:
        """A transient-local (latched) reliable profile."""
        return cls(depth=depth, durability="transient_local")

    def to_yaml_node(self) -> dict[str, Any]:
        """The mapping rosbag2 writes for this profile (its key order)."""
        node = asdict(self)
        for key in _DURATIONS:
            node[key] = dict(zip(("sec", "nsec"), map(int, node[key]), strict=True))
        return node

    @classmethod
    def from_rclpy(cls, qos: Any) -> QosProfile:
        """From an ``rclpy.qos.QoSProfile`` (an endpoint's offered profile); reads its
        attributes only, so this module imports no rclpy (the reverse, for playing back, is
        :func:`fuzzy_hdc_ros.cli.ros_graph.offered_qos`)."""

        def dur(d: Any) -> tuple[int, int]:
            ns = int(d.nanoseconds)
            if ns <= 0 or ns >= 2**63 - 1 or divmod(ns, 10**9) in _INFINITE:
                return INFINITE
            return divmod(ns, 10**9)

        return cls(
            **{n: str(getattr(qos, n).name).lower() for n in _POLICIES},
            **{n: dur(getattr(qos, n)) for n in _DURATIONS},
            depth=int(qos.depth),
            avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
        )


def dump_profiles(profiles: list[QosProfile]) -> str:
    """The channel metadata value ``offered_qos_profiles`` (YAML text, no final newline)."""
    return dump([p.to_yaml_node() for p in profiles]) if profiles else ""


def parse_profiles(text: str | list[Any] | None) -> list[QosProfile]:
    """Parse an ``offered_qos_profiles`` value (YAML text or a parsed list) of any metadata
    version; [] when empty. ValueError when it is not a list of profiles."""
    from rosbags.rosbag2.metadata import parse_qos

    node = load(text) if isinstance(text, str) else text
    if not node:
        return []
    if not isinstance(node, list) or not all(isinstance(item, dict) for item in node):
        raise ValueError("offered_qos_profiles is not a YAML list of mappings")
    default = QosProfile().to_yaml_node()
    try:  # rosbags needs every key: the ones a writer left out get rosbag2's defaults
        parsed = parse_qos([{**default, "depth": 0, **item} for item in node])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"malformed offered_qos_profiles ({exc})") from None

    def dur(t: Any) -> tuple[int, int]:
        pair = (int(t.sec), int(t.nsec))
        return INFINITE if pair in _INFINITE else pair

    return [
        QosProfile(
            **{n: getattr(q, n).name.lower() for n in _POLICIES},
            **{n: dur(getattr(q, n)) for n in _DURATIONS},
            depth=int(q.depth or 0),
            avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions),
        )
        for q in parsed
    ]
