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
    and ``joint_states``, after the step. Both parts carry the tick's one stamp.

    Every message is a pre-sized buffer made once (:meth:`configure`) and patched in place
    per tick: a tick builds no message object. With ``reuse`` the same bytearrays (and
    lists of them) are handed out every tick, valid until the next one (a consumer copies
    what it keeps: ``bytes(m)``); without it, immutable copies.
    """

    def __init__(self, cfg: Config, joint_name: str, publish_clock: bool) -> None:
        model = cfg.model
        self._model = model
        self._clock = publish_clock
        self._n_states = model.n_states
        self._two_inputs = len(model.inputs) > 1
        self.reuse = False
        head = (topics.CLOCK,) if publish_clock else ()
        applied = (topics.APPLIED_VALVE_VOLTAGE,)
        if self._two_inputs:
            applied += (topics.APPLIED_DISTURBANCE_FORCE,)
        self.head_topics: tuple[str, ...] = head + applied
        bounds = topics.bounds_topics(model.state_names)
        self.state_topics: tuple[str, ...] = (*bounds, topics.JOINT_STATES)
        self._joint = wire.JointStateTemplate(joint_name)
        self._clock_msg = bytearray(wire.clock(0, 0))
        self._inputs_msgs = [bytearray(wire.float64(0.0)) for _ in applied]
        self._head_msgs = ([self._clock_msg] if publish_clock else []) + self._inputs_msgs
        self.configure(cfg)

    def configure(self, cfg: Config) -> None:
        """Take the layout (K) and the effort's parameters of ``cfg``: the bounds buffers
        (prefix, then the 2K doubles, written through a byte view of each)."""
        k = self._k = cfg.k
        prefix = wire.bounds_prefix(k)
        self._bounds = [bytearray(prefix) + bytes(16 * k) for _ in range(self._n_states)]
        self._targets = [memoryview(b)[len(prefix) :] for b in self._bounds]
        self._state_msgs: list = [*self._bounds, self._joint.buffer]
        self._effort = effort_function(self._model, cfg.params)
        self._x: np.ndarray | None = None  # the state the byte views below are of
        self._sources: list[memoryview] = []
        self._doubles: memoryview | None = None

    def _source(self, x: np.ndarray) -> None:
        """Byte views of each state of ``x`` and a flat view of its doubles, made once per
        state array (a stepper keeps its array from tick to tick)."""
        self._x = x
        if x.dtype != np.float64 or x.shape != (self._n_states, self._k, 2):
            raise ValueError(f"state of shape {x.shape} and type {x.dtype}, not the layout's")
        raw = memoryview(np.ascontiguousarray(x) if not x.flags.c_contiguous else x).cast("B")
        n = 16 * self._k
        self._sources = [raw[i * n : (i + 1) * n] for i in range(self._n_states)]
        self._doubles = raw.cast("d")

    def _out(self, msgs: list) -> list:
        return msgs if self.reuse else [bytes(m) for m in msgs]

    def head(self, t_ns: int, inputs: np.ndarray) -> list:
        """The messages of :attr:`head_topics` of a tick stamped ``t_ns`` with ``inputs``."""
        if self._clock:
            wire.patch_clock(self._clock_msg, *divmod(t_ns, _NS))
        msgs = self._inputs_msgs
        wire.patch_float64(msgs[0], inputs[0])
        if self._two_inputs:
            wire.patch_float64(msgs[1], inputs[1])
        return self._out(self._head_msgs)

    def state(self, t_ns: int, x: np.ndarray, inputs: np.ndarray) -> list:
        """The messages of :attr:`state_topics`: the state ``x`` after the tick stamped
        ``t_ns``, which applied ``inputs`` (the bounds are byte copies of ``x``'s states;
        joint position and velocity the core midpoints of the first two states)."""
        if x is not self._x or not x.flags.c_contiguous:
            self._source(x)
        for target, source in zip(self._targets, self._sources, strict=True):
            target[:] = source
        d, core = self._doubles, 2 * self._k - 2  # the core cut of state 0: d[core : core + 2]
        vel = core + 2 * self._k
        sec, nsec = divmod(t_ns, _NS)
        self._joint.patch(
            sec,
            nsec,
            0.5 * (d[core] + d[core + 1]),
            0.5 * (d[vel] + d[vel + 1]),
            self._effort(x, inputs),
        )
        return self._out(self._state_msgs)
