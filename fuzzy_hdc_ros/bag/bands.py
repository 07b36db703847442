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
ALPHA = topics.ALPHA_LEVELS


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
    """Decimated series: ``t`` (s from bag start), ``lower``/``upper`` (N, K) for bounds
    topics; for ``applied_valve_voltage`` ``lower``/``upper`` (N, 1) and ``mean`` (N,)."""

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
    alpha_levels: np.ndarray | None = None
    fast_path: bool = True
    #: what the reader checked (None for bands not read from a bag)
    integrity: Integrity | None = None


def _select(reader: BagReader) -> dict[int, str]:
    """channel id -> role (a state name, VOLTAGE or ALPHA)."""
    roles: dict[int, str] = {}
    taken: set[str] = set()
    for cid, info in sorted(reader.channels.items()):
        role = last_name(info.name)
        ok = (role in STATES or role == ALPHA) and info.type == topics.MULTIARRAY
        ok = ok or (role == VOLTAGE and info.type == topics.FLOAT64)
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
    if role == VOLTAGE:
        return np.array([cdr.decode_float64(payload)])
    return cdr.decode_multiarray(payload).data


def load_bands(path: str, max_points: int = 2000) -> BandData:
    """Read the bounds, voltage and alpha-level topics of a bag, decimated to ``max_points``."""
    with BagReader(path) as reader:
        roles = _select(reader)
        if not any(r in STATES or r == VOLTAGE for r in roles.values()):
            raise BagError(
                f"{path}: no bounds topics ({', '.join(STATES)}) or {VOLTAGE} in this bag"
            )
        if reader.start_ns is None:
            raise BagError(f"{path}: the bag holds no messages")
        t0, span = reader.start_ns, max(1, reader.duration_ns + 1)
        nbins = max(1, min(max_points, reader.message_count))
        pass_ = _Pass(roles, t0, span, nbins)
        if reader.has_loose_messages:
            pass_.messages(reader)
        for chunk in reader.chunks(channels=roles):
            for cid, pos in chunk.positions.items():
                if cid in roles and len(pos):
                    pass_.fold(cid, chunk.data, pos)
        out = BandData(alpha_levels=pass_.alpha, fast_path=pass_.fast, integrity=reader.integrity)
        centers = ((np.arange(nbins) + 0.5) * span / nbins) / 1e9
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
            else:
                out.states[roles[cid]] = bands
        return out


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
        starts, lengths = pos.data_starts, pos.data_lengths
        if self.roles[cid] == ALPHA:
            if self.alpha is None:
                self.alpha = _alpha(memoryview(data)[starts[0] : starts[0] + lengths[0]])
            return
        raw = np.frombuffer(data, np.uint8)
        try:
            if self.roles[cid] == VOLTAGE:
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
        bins = _bins(pos.log_times, self.t0, self.span, self.nbins)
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
