"""What the device publishes and receives (names of :mod:`fuzzy_hdc_ros.interface.topics`),
and the serialized messages of one tick (layouts of :mod:`fuzzy_hdc_ros.interface.wire`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzy_hdc_ros.device.config import Config
from fuzzy_hdc_ros.device.effort import effort_function
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.models.base import ModelSpec

_NS = 1_000_000_000


@dataclass(frozen=True)
class Channel:
    """One topic of the device: its name, ROS type name and whether it is latched
    (transient local, depth 1)."""

    topic: str
    type: str
    latched: bool = False


def output_channels(model: ModelSpec, publish_clock: bool) -> tuple[Channel, ...]:
    """Every topic the device publishes, for ``model``."""
    out = [Channel(s, topics.MULTIARRAY) for s in topics.bounds_topics(model.state_names)]
    out += [
        Channel(topics.ALPHA_LEVELS, topics.MULTIARRAY, latched=True),
        Channel(topics.MODEL_CONFIG, topics.STRING, latched=True),
        Channel(topics.APPLIED_VALVE_VOLTAGE, topics.FLOAT64),
    ]
    if len(model.inputs) > 1:
        out.append(Channel(topics.APPLIED_DISTURBANCE_FORCE, topics.FLOAT64))
    out += [
        Channel(topics.JOINT_STATES, topics.JOINT_STATE),
        Channel(topics.DIAGNOSTICS, topics.DIAGNOSTIC_ARRAY),
    ]
    if publish_clock:
        out.append(Channel(topics.CLOCK, topics.CLOCK_TYPE))
    return tuple(out)


def input_channels(model: ModelSpec) -> tuple[Channel, ...]:
    """The command topics of ``model`` (the force only for models with a force input)."""
    names = (topics.VALVE_VOLTAGE, topics.DISTURBANCE_FORCE)[: min(len(model.inputs), 2)]
    return tuple(Channel(n, topics.FLOAT64) for n in names)


class TickMessages:
    """The messages of one tick, in publication order, in two parts: the head (``/clock``
    when the device is the time source, then the applied inputs), published as the tick
    takes its inputs, before the step; then, on publishing ticks, the bounds of every state
    and ``joint_states``, after the step. Both parts carry the tick's one stamp."""

    def __init__(self, cfg: Config, joint_name: str, publish_clock: bool) -> None:
        model = cfg.model
        self._model = model
        self._clock = publish_clock
        self._n_states = model.n_states
        self._two_inputs = len(model.inputs) > 1
        head = (topics.CLOCK,) if publish_clock else ()
        applied = (topics.APPLIED_VALVE_VOLTAGE,)
        if self._two_inputs:
            applied += (topics.APPLIED_DISTURBANCE_FORCE,)
        self.head_topics: tuple[str, ...] = head + applied
        bounds = topics.bounds_topics(model.state_names)
        self.state_topics: tuple[str, ...] = (*bounds, topics.JOINT_STATES)
        self._joint = wire.JointStateTemplate(joint_name)
        self.configure(cfg)

    def configure(self, cfg: Config) -> None:
        """Take the layout (K) and the effort's parameters of ``cfg``."""
        self._prefix = wire.bounds_prefix(cfg.k)
        self._effort = effort_function(self._model, cfg.params)

    def head(self, t_ns: int, inputs: np.ndarray) -> list[bytes]:
        """The messages of :attr:`head_topics` of a tick stamped ``t_ns`` with ``inputs``."""
        msgs = [wire.clock(*divmod(t_ns, _NS))] if self._clock else []
        msgs.append(wire.float64(inputs[0]))
        if self._two_inputs:
            msgs.append(wire.float64(inputs[1]))
        return msgs

    def state(self, t_ns: int, x: np.ndarray, inputs: np.ndarray) -> list[bytes]:
        """The messages of :attr:`state_topics`: the state ``x`` after the tick stamped
        ``t_ns``, which applied ``inputs``."""
        sec, nsec = divmod(t_ns, _NS)
        prefix = self._prefix
        msgs = [prefix + x[i].tobytes() for i in range(self._n_states)]
        core = x[:2, -1].tolist()  # [[y_lo, y_up], [v_lo, v_up]] at the core
        msgs.append(
            self._joint.encode(
                sec,
                nsec,
                0.5 * (core[0][0] + core[0][1]),
                0.5 * (core[1][0] + core[1][1]),
                self._effort(x, inputs),
            )
        )
        return msgs
