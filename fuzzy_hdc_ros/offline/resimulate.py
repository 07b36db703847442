"""Re-simulation of a node recording: the recorded applied inputs, tick by tick, through the
same stepper the node built; the result is compared with the recorded bounds.

Only what the bag holds intact is re-simulated: every chunk is CRC-checked first, and a
damaged chunk (its messages' log-time span from the chunk index) refuses the bag with the
span named, or, with ``allow_gaps``, is skipped: the span after it starts again from its first
complete recorded state (all bounds of one tick), or from the initial state at the next
start or reset; a span that cannot start again (no configuration, a crisp auxiliary state such
as a valve spool that the bag does not hold, an attainable set) is skipped up to the next
start or reset. Model times after a gap are counted from the log times. What a damaged
span held cannot be seen: a parameter change announced inside it (its ``model_config``
lost) is not re-simulated after it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.interface import topics

#: bag topics by their last name component
CONFIG, VOLTAGE = topics.MODEL_CONFIG, topics.APPLIED_VALVE_VOLTAGE
FORCE = topics.APPLIED_DISTURBANCE_FORCE


@dataclass(frozen=True)
class Gap:
    """A damaged chunk of a bag: its offset, the log times (ns) of its first and last
    message, and why."""

    offset: int
    start_ns: int
    end_ns: int
    why: str

    def describe(self, t0_ns: int) -> str:
        a, b = (self.start_ns - t0_ns) * 1e-9, (self.end_ns - t0_ns) * 1e-9
        return f"log time {a:.6g} .. {b:.6g} s of the recording ({self.why})"


@dataclass
class Resimulation:
    """Re-simulated states at the recorded bounds messages, and how far they are off."""

    model: str
    state_names: tuple[str, ...]
    levels: np.ndarray
    t: list[float] = field(default_factory=list)  # model time of each compared tick, s
    x: list[np.ndarray] = field(default_factory=list)  # (n, K, 2) per compared tick
    ticks: int = 0
    compared: int = 0
    #: the divergences met, as the node met them (it held its model until the next reset)
    faults: list[str] = field(default_factory=list)
    max_abs_diff: float = 0.0
    #: the spans skipped (allow_gaps), one line each: the damaged span and where it resumed
    skipped: list[str] = field(default_factory=list)


def damaged_gaps(reader: Any) -> list[Gap]:
    """Every chunk read and CRC-checked (file order); the damaged ones as gaps, in time
    order. InvalidInputError when a damaged chunk cannot be placed in time."""
    for _ in reader.chunks():
        pass
    gaps = []
    for offset, start, end in reader.integrity.damaged_chunks:
        if start is None or end is None or end < start:
            raise InvalidInputError(
                f"{reader.path}: the chunk at offset {offset} is damaged and no index says "
                "which span it held: cannot re-simulate around it"
            )
        gaps.append(Gap(offset, int(start), int(end), f"chunk at offset {offset} damaged"))
    return sorted(gaps, key=lambda g: g.start_ns)


class _Replay:
    """The re-simulation state machine over the messages in log-time order."""

    def __init__(self, path: str | Path, names: dict[str, str], t0_ns: int) -> None:
        self.path, self.names, self.t0 = path, names, t0_ns
        self.model: Any = None
        self.specs: Any = None
        self.res: Resimulation | None = None
        self.cfg: Any = None
        self.st: Any = None
        self.inputs: list[float] = []
        self.held = False
        #: waiting after a gap: the gap's description; the bounds collected of this tick
        self.waiting: str | None = None
        self.collected: dict[int, np.ndarray] = {}
        self.last_tick_ns: int | None = None

    # ----------------------------------------------------------------- configurations
    def config(self, data: str, log_ns: int) -> None:
        from fuzzy_hdc_ros.device import config as configs
        from fuzzy_hdc_ros.device.spec import all_specs
        from fuzzy_hdc_ros.models import registry

        try:
            desc = json.loads(data)
            if self.model is None:
                self.model = registry.get(desc["model"])
                self.specs = all_specs(self.model)
                m = self.model
                self.res = Resimulation(m.name, m.state_names, np.array([]))
                self.bounds = {
                    self.names[s]: i
                    for i, s in enumerate(topics.bounds_topics(m.state_names))
                    if s in self.names
                }
            cfg = configs.build(self.model, self.specs, desc["parameters"])
            event = desc["event"]
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"{self.path}: a model_config message is unusable: {exc}"
            ) from None
        self.cfg = cfg
        if event in ("start", "reset") or (self.st is None and self.waiting is None):
            self.st, self.held = cfg.make_stepper(), False
            self._resumed(log_ns, f"the {event} at log time {(log_ns - self.t0) * 1e-9:.6g} s")
        elif self.st is not None and self.waiting is None:
            self.st = cfg.continue_stepper(self.st)  # live change: same state and time
        self.res.levels = alpha_levels(cfg.k)

    def _resumed(self, log_ns: int, how: str) -> None:
        if self.waiting is not None:
            self.res.skipped.append(f"{self.waiting}; resumed at {how}")
            self.waiting = None
        self.collected = {}
        self.inputs = []
        self.last_tick_ns = log_ns

    # ----------------------------------------------------------------- gaps
    def gap(self, g: Gap) -> None:
        """The messages of ``g`` are lost: wait for a recorded state (or a start or reset)."""
        text = g.describe(self.t0)
        self.waiting = text if self.waiting is None else f"{self.waiting}; {text}"
        self.collected, self.inputs = {}, []

    def _restart(self, log_ns: int) -> None:
        """All bounds of one tick after a gap: go on from them (where the bag holds the
        whole state)."""
        cfg, model = self.cfg, self.model
        if cfg is None or cfg.extension or model.aux_on(cfg.params):
            # nothing to go on from (the samples of an attainable set, or a crisp auxiliary
            # state, are not in the bag): wait for a start or a reset
            return
        x = np.stack([self.collected[i] for i in range(model.n_states)])
        st = cfg.make_stepper()
        if x.shape != st.x.shape:
            return
        # the ticks lost, counted from the log times (the node ticks once per period)
        since = self.t0 if self.last_tick_ns is None else self.last_tick_ns
        before = 0 if self.st is None else self.st.step_index
        rate = float(cfg.values.get("real_time_factor", 1.0))
        lost = max(round((log_ns - since) * 1e-9 * rate / cfg.period), 0)
        st.x[:] = x
        st.step_index = before + lost * cfg.substeps
        self.st, self.held = st, False
        self._resumed(log_ns, f"the state recorded at log time {(log_ns - self.t0) * 1e-9:.6g} s")

    # ----------------------------------------------------------------- messages
    def message(self, topic: str, data: Any, log_ns: int, force: str | None) -> None:
        if self.res is None:
            return  # no configuration yet (a damaged first chunk): nothing can run
        res, st = self.res, self.st
        if topic in self.bounds:
            got = np.asarray(data, dtype=float).reshape(-1, 2)
            i = self.bounds[topic]
            if self.waiting is not None:
                self.collected[i] = got
                if len(self.collected) == self.model.n_states:
                    self._restart(log_ns)
                return
            if st is None:
                return
            if i == 0:
                res.t.append(st.t)
                res.x.append(st.x.copy())
            res.compared += 1
            if got.shape != st.x[i].shape:
                raise InvalidInputError(f"{self.path}: a {topic} message has {got.size} values")
            res.max_abs_diff = max(res.max_abs_diff, float(np.abs(got - st.x[i]).max()))
            return
        if topic == self.names[VOLTAGE]:
            self.inputs = [float(data)]
            self.collected = {}
        elif topic == force:
            self.inputs.append(float(data))
        else:
            return  # a topic the re-simulation does not read
        n_in = len(self.model.inputs)
        if self.waiting is not None or st is None or self.held:
            return
        if len(self.inputs) == n_in or (force is None and len(self.inputs) == 1):
            # a tick publishes its inputs before its step: the inputs of a tick that
            # diverged are recorded, its state is not
            err = st.advance_held(
                self.cfg.substeps, self.inputs + [0.0] * (n_in - len(self.inputs))
            )
            self.inputs = []
            self.last_tick_ns = log_ns
            if err is not None:
                res.faults.append(str(err))
                self.held = True
                return
            res.ticks += 1


def _bounds(reader: Any, name: str) -> bool:
    """A bounds topic: Float64MultiArray named like a state of a registered model."""
    from fuzzy_hdc_ros.models import registry

    states = {s for m in registry.names() for s in registry.get(m).state_names}
    return topics.last_name(name) in states and reader.topics[name].type.endswith(
        "Float64MultiArray"
    )


def recorded_gaps(reader: Any) -> list[Gap]:
    """The spans an earlier ``reindex`` found lost (the copy's ``custom_data``,
    :data:`~fuzzy_hdc_ros.bag.reindex.LOST_SPANS`), as gaps in time order."""
    from fuzzy_hdc_ros.bag.reindex import LOST_SPANS

    custom = (reader.metadata or {}).get("custom_data") or {}
    try:
        spans = json.loads(custom.get(LOST_SPANS, "[]")) if isinstance(custom, dict) else []
        return sorted(Gap(-1, int(a), int(b), str(why)) for a, b, why in spans)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{reader.path}: its record of lost spans is unusable: {exc}"
        ) from None


def _stream(reader: Any, wanted: set[str], gaps: list[Gap]):
    """``("message", BagMessage)`` in log-time order, chunk by chunk, with ``("gap", Gap)``
    where a damaged chunk's messages would be (between the intact chunks around it), and
    where a recorded gap (offset -1) starts (before the first message after its start)."""
    timed = [g for g in gaps if g.offset < 0]
    for kind, item in _chunked(reader, wanted, [g for g in gaps if g.offset >= 0]):
        while kind == "message" and timed and item.log_time_ns > timed[0].start_ns:
            yield "gap", timed.pop(0)
        yield kind, item
    for g in timed:
        yield "gap", g


def _chunked(reader: Any, wanted: set[str], gaps: list[Gap]):
    """:func:`_stream` for the damaged chunks."""
    from fuzzy_hdc_ros.bag.rclpy_serialization import deserializer
    from fuzzy_hdc_ros.bag.reader import BagMessage

    if reader.has_loose_messages:  # an unchunked file: read as far as it is intact
        for m in reader.messages(sorted(wanted)):
            yield "message", m
        return
    order = sorted(reader.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
    place = {c.chunk_start_offset: i for i, c in enumerate(order)}
    damaged = {g.offset: g for g in gaps}
    cids = {c: info for c, info in reader.channels.items() if info.name in wanted}
    decode = {c: deserializer(info.type) for c, info in cids.items()}
    done = -1
    for view in reader.chunks(order="time", channels=set(cids)):
        i = place[view.offset]
        for j in range(done + 1, i):
            if order[j].chunk_start_offset in damaged:
                yield "gap", damaged[order[j].chunk_start_offset]
        done = i
        for cid, log, pub, data in view.messages(set(cids)):
            info = cids[cid]
            msg = reader.decoded(decode[cid], info, data)
            yield "message", BagMessage(info.name, info.type, log, pub, data, msg)
    for j in range(done + 1, len(order)):
        if order[j].chunk_start_offset in damaged:
            yield "gap", damaged[order[j].chunk_start_offset]


def resimulate(path: str | Path, allow_gaps: bool = False) -> Resimulation:
    """Replay the applied U (and F_d) of a bag written by ``hdc_node`` with ``record_path``.

    InvalidInputError (one line) when the bag is not such a recording, when it has a damaged
    chunk (naming its span; ``allow_gaps``: the intact spans only, module docstring) or
    when nothing could be re-simulated; BagFormatError (one line) for a message that does not
    decode."""
    from fuzzy_hdc_ros.bag.reader import BagReader

    with BagReader(path) as reader:
        names = {topics.last_name(name): name for name in reader.topics}
        if CONFIG not in names or VOLTAGE not in names:
            raise InvalidInputError(
                f"{path}: not a hdc_node recording (needs the topics {CONFIG} and {VOLTAGE})"
            )
        t0 = reader.start_ns or 0
        gaps = sorted(damaged_gaps(reader) + recorded_gaps(reader), key=lambda g: g.start_ns)
        if gaps and not allow_gaps:
            more = f" (and {len(gaps) - 1} more damaged chunk(s))" if len(gaps) > 1 else ""
            raise InvalidInputError(
                f"{path}: cannot reproduce {gaps[0].describe(t0)}{more}; --allow-gaps "
                "re-simulates the intact spans only"
            )
        replay = _Replay(path, names, t0)
        force = names.get(FORCE)
        # the configuration, the applied inputs and the bounds (any model's state names)
        keep = {CONFIG, VOLTAGE, FORCE}
        wanted = {n for n in reader.topics if topics.last_name(n) in keep or _bounds(reader, n)}
        for kind, item in _stream(reader, wanted, gaps):
            if kind == "gap":
                replay.gap(item)
            elif item.topic == names[CONFIG]:
                replay.config(item.msg.data, item.log_time_ns)
            else:
                replay.message(item.topic, item.msg.data, item.log_time_ns, force)
        res = replay.res
        if res is not None and replay.waiting is not None:
            res.skipped.append(f"{replay.waiting}; not resumed before the end of the recording")
    if res is None or res.ticks == 0:
        where = f" ({gaps[0].describe(t0)})" if gaps else ""
        raise InvalidInputError(
            f"{path}: the recording has no ticks that can be re-simulated{where}"
        )
    return res


def as_solution(res: Resimulation):
    """The re-simulated samples as a :class:`~fuzzy_hdc_ros.solver.integrate.Solution`."""
    from fuzzy_hdc_ros.solver.integrate import Solution

    x = np.array(res.x)
    n = len(res.state_names)
    return Solution(
        np.array(res.t),
        x,
        np.full((len(x), n), -1, dtype=np.int8),
        np.zeros((n, 3), dtype=np.int64),
        res.levels,
        res.state_names,
    )
