"""Alpha-level bands from a bag, decimated to a fixed number of time bins, which no library
does: each bin keeps the envelope of the cuts it covers (min of the lower bounds, max of the
upper bounds), so no excursion is hidden by the decimation.

Chunks come from :meth:`BagReader.chunks` (CRC-checked; damaged ones are skipped with a
warning); a topic's messages of one chunk are decoded at once with numpy
(:func:`fuzzy_hdc_ros.interface.cdr.decode_batch`, tested against rclpy's deserializer),
message by message where their layouts differ.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fuzzy_hdc_ros.bag import mcapio
from fuzzy_hdc_ros.bag.errors import BagError
from fuzzy_hdc_ros.bag.integrity import Integrity
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.interface import cdr, topics
from fuzzy_hdc_ros.interface.topics import last_name

STATES = topics.STATES
VOLTAGE = topics.APPLIED_VALVE_VOLTAGE
SETPOINT = topics.POSITION_SETPOINT
ALPHA = topics.ALPHA_LEVELS
#: the std_msgs/Float64 topics read (one value per message)
SCALARS = (VOLTAGE, SETPOINT)


@dataclass
class _Acc:
    """Per-topic bin accumulator."""

    width: int = 0
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    mean: np.ndarray | None = None
    count: np.ndarray | None = None


@dataclass
class Bands:
    """Decimated series: ``t`` (s from the origin, by default the bag's start),
    ``lower``/``upper`` (N, K) for bounds topics; for the Float64 topics (``SCALARS``)
    ``lower``/``upper`` (N, 1) and ``mean`` (N,)."""

    topic: str
    t: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    mean: np.ndarray | None = None
    messages: int = 0


@dataclass
class BandData:
    """What :func:`load_bands` found."""

    states: dict[str, Bands] = field(default_factory=dict)
    voltage: Bands | None = None
    #: a closed loop's ``position_setpoint`` (hdc_node with controller:=pid records it)
    setpoint: Bands | None = None
    alpha_levels: np.ndarray | None = None
    fast_path: bool = True
    #: what the reader checked (None for bands not read from a bag)
    integrity: Integrity | None = None
    #: log time (ns) of t = 0 and the bag's last log time (None for bands not from a bag)
    origin_ns: int | None = None
    end_ns: int | None = None

    def series(self) -> list[Bands]:
        """Every series held (states, voltage, setpoint)."""
        more = [b for b in (self.voltage, self.setpoint) if b is not None]
        return [*self.states.values(), *more]


def _select(reader: BagReader) -> dict[int, str]:
    """channel id -> role (a state name, VOLTAGE or ALPHA)."""
    roles: dict[int, str] = {}
    taken: set[str] = set()
    for cid, info in sorted(reader.channels.items()):
        role = last_name(info.name)
        ok = (role in STATES or role == ALPHA) and info.type == topics.MULTIARRAY
        ok = ok or (role in SCALARS and info.type == topics.FLOAT64)
        if ok and role not in taken:
            roles[cid] = role
            taken.add(role)
    return roles


def _bins(t_ns: np.ndarray, t0: int, span: int, nbins: int) -> np.ndarray:
    return np.clip(((t_ns - t0) * nbins) // span, 0, nbins - 1).astype(np.int64)


def _accumulate(acc: _Acc, bins: np.ndarray, values: np.ndarray, nbins: int) -> None:
    """Fold (n, 2K) rows [lo0, hi0, lo1, hi1, ...] (or (n, 1)) into the bins."""
    if values.shape[0] == 0:
        return
    if acc.lo is None:
        acc.width = values.shape[1]
        width = max(1, acc.width // 2) if acc.width > 1 else 1
        acc.lo = np.full((nbins, width), np.inf)
        acc.hi = np.full((nbins, width), -np.inf)
        acc.mean = np.zeros(nbins)
        acc.count = np.zeros(nbins, dtype=np.int64)
    if values.shape[1] != acc.width:
        raise BagError("bounds messages change their number of alpha levels within the bag")
    if acc.width > 1:
        lo, hi = values[:, 0::2], values[:, 1::2]
    else:
        lo = hi = values
    order = np.argsort(bins, kind="stable")
    b = bins[order]
    starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
    ub = b[starts]
    acc.lo[ub] = np.minimum(acc.lo[ub], np.minimum.reduceat(lo[order], starts, axis=0))
    acc.hi[ub] = np.maximum(acc.hi[ub], np.maximum.reduceat(hi[order], starts, axis=0))
    acc.mean[ub] += np.add.reduceat(values[order].mean(axis=1), starts)
    acc.count[ub] += np.diff(np.r_[starts, len(b)])


def _decode_one(role: str, payload: bytes | memoryview) -> np.ndarray:
    if role in SCALARS:
        return np.array([cdr.decode_float64(payload)])
    return cdr.decode_multiarray(payload).data


def load_bands(
    path: str,
    max_points: int = 2000,
    origin_ns: int | None = None,
    since_ns: int | None = None,
    until_ns: int | None = None,
) -> BandData:
    """Read the bounds, voltage, setpoint and alpha-level topics of a bag, decimated to
    ``max_points``; only the messages logged in ``[since_ns, until_ns]`` (default: all), with
    time counted from ``origin_ns`` (default: the bag's start)."""
    with BagReader(path) as reader:
        roles = _select(reader)
        if not any(r in STATES or r == VOLTAGE for r in roles.values()):
            raise BagError(
                f"{path}: no bounds topics ({', '.join(STATES)}) or {VOLTAGE} in this bag"
            )
        if reader.start_ns is None:
            raise BagError(f"{path}: the bag holds no messages")
        end = reader.start_ns + reader.duration_ns
        t0 = reader.start_ns if since_ns is None else max(reader.start_ns, since_ns)
        t1 = end if until_ns is None else min(end, until_ns)
        if t1 < t0:
            raise BagError(f"{path}: no messages in the time window asked for")
        span = t1 - t0 + 1
        nbins = max(1, min(max_points, reader.message_count))
        pass_ = _Pass(roles, t0, span, nbins)
        if reader.has_loose_messages:
            pass_.messages(reader)
        for chunk in reader.chunks(channels=roles):
            for cid, pos in chunk.positions.items():
                if cid in roles and len(pos):
                    pass_.fold(cid, chunk.data, pos)
        origin = reader.start_ns if origin_ns is None else origin_ns
        out = BandData(
            alpha_levels=pass_.alpha,
            fast_path=pass_.fast,
            integrity=reader.integrity,
            origin_ns=origin,
            end_ns=end,
        )
        centers = ((np.arange(nbins) + 0.5) * span / nbins + (t0 - origin)) / 1e9
        for cid, acc in pass_.accs.items():
            if acc.lo is None:
                continue
            keep = acc.count > 0
            bands = Bands(
                topic=reader.channels[cid].name,
                t=centers[keep],
                lower=acc.lo[keep],
                upper=acc.hi[keep],
                mean=acc.mean[keep] / acc.count[keep],
                messages=int(acc.count.sum()),
            )
            if roles[cid] == VOLTAGE:
                out.voltage = bands
            elif roles[cid] == SETPOINT:
                out.setpoint = bands
            else:
                out.states[roles[cid]] = bands
        return out


def time_span(path: str) -> tuple[int, int]:
    """The first and last log time (ns) of a bag; BagError when it holds no messages."""
    with BagReader(path) as reader:
        if reader.start_ns is None:
            raise BagError(f"{path}: the bag holds no messages")
        return reader.start_ns, reader.start_ns + reader.duration_ns


def load_aligned(
    paths: list[str],
    max_points: int = 2000,
    start_s: float | None = None,
    end_s: float | None = None,
) -> tuple[list[BandData], bool]:
    """:func:`load_bands` of each bag on one time axis: counted from the earliest start when
    their log times overlap (one clock: a node's bag and a ``record`` bag of the same run),
    else each from its own start; ``start_s``/``end_s`` window that axis. Returns the bands
    and whether they share the origin."""
    spans = [time_span(p) for p in paths]
    aligned = all(a[0] <= b[1] and b[0] <= a[1] for a in spans for b in spans)
    origins = [min(s[0] for s in spans)] * len(spans) if aligned else [s[0] for s in spans]
    out = []
    for path, origin in zip(paths, origins, strict=True):
        since = None if start_s is None else origin + round(start_s * 1e9)
        until = None if end_s is None else origin + round(end_s * 1e9)
        out.append(load_bands(path, max_points, origin, since, until))
    return out, aligned


class _Pass:
    """Folds the messages of one bag into the bin accumulators."""

    def __init__(self, roles: dict[int, str], t0: int, span: int, nbins: int):
        self.roles, self.t0, self.span, self.nbins = roles, t0, span, nbins
        self.accs = {cid: _Acc() for cid, r in roles.items() if r != ALPHA}
        self.alpha: np.ndarray | None = None
        self.fast = True
        self._templates: dict[int, cdr.MultiArray] = {}

    def fold(self, cid: int, data: bytes, pos: mcapio.MessagePositions) -> None:
        """One channel's messages of a chunk, decoded at once where their layout allows."""
        starts, lengths, times = pos.data_starts, pos.data_lengths, pos.log_times
        if self.roles[cid] == ALPHA:
            if self.alpha is None:
                self.alpha = _alpha(memoryview(data)[starts[0] : starts[0] + lengths[0]])
            return
        inside = (times >= self.t0) & (times < self.t0 + self.span)
        if not inside.all():
            starts, lengths, times = starts[inside], lengths[inside], times[inside]
            if not len(starts):
                return
        raw = np.frombuffer(data, np.uint8)
        try:
            if self.roles[cid] in SCALARS:
                if np.any(lengths < 12) or raw[starts].any() or np.any(raw[starts + 1] != 1):
                    raise ValueError("not little-endian Float64 messages")
                values = raw[starts[:, None] + (4 + np.arange(8))].copy().view("<f8")
            else:
                values, self._templates[cid] = cdr.decode_batch(
                    data, starts, lengths, self._templates.get(cid)
                )
        except ValueError:  # not all alike: one by one (a malformed one raises ValueError)
            self.fast = False
            view = memoryview(data)
            values = np.vstack(
                [
                    _decode_one(self.roles[cid], view[s : s + n])
                    for s, n in zip(starts, lengths, strict=True)
                ]
            )
        bins = _bins(times, self.t0, self.span, self.nbins)
        _accumulate(self.accs[cid], bins, values.reshape(len(starts), -1), self.nbins)

    def messages(self, reader: BagReader) -> None:
        """A bag whose messages sit outside chunks: message by message."""
        self.fast = False
        names = {reader.channels[c].name: c for c in self.roles}
        for m in reader.messages(list(names), raw=True):
            cid = names[m.topic]
            pos = mcapio.MessagePositions(
                *(np.array([v]) for v in (m.log_time_ns, 0, 0, len(m.data), 0))
            )
            self.fold(cid, m.data, pos)


def _alpha(payload: memoryview) -> np.ndarray | None:
    try:
        return cdr.decode_multiarray(payload).data.copy()
    except ValueError:
        return None
