"""``BagWriter``: MCAP bags as rosbag2's MCAP storage plugin (Jazzy) writes them.

Profile ``ros2``; one ``ros2msg`` schema per type (definition with its dependencies);
``cdr`` channels with metadata ``offered_qos_profiles`` and ``topic_type_hash``; log time =
receive time, publish time = source time (ns); chunked (zstd by default) with message
indexes, chunk indexes and statistics; at close the ``rosbag2`` metadata record with
``serialized_metadata`` (version 9).

Crash safety: every chunk is flushed to the OS as soon as it is complete, and a chunk is
closed when it reaches ``chunk_size`` bytes or spans ``chunk_interval`` seconds of log time.
After a SIGKILL the reader recovers every completed chunk, so at most the open chunk is lost:
at most ``chunk_size`` bytes and ``chunk_interval`` s of data (defaults 768 KiB, 1 s).
"""

from __future__ import annotations

import contextlib
import threading
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag import msgdefs
from fuzzy_hdc_ros.bag.errors import BagError, BagWriteError
from fuzzy_hdc_ros.bag.qos import QosProfile, dump_profiles

#: libmcap's default chunk size, which rosbag2 uses
DEFAULT_CHUNK_SIZE = 768 * 1024
DEFAULT_CHUNK_INTERVAL = 1.0
COMPRESSIONS = ("zstd", "lz4", "none")


def library_string() -> str:
    """The MCAP header ``library`` (rosbag2 writes ``libmcap <version>``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        mcap_version = version("mcap")
    except PackageNotFoundError:
        mcap_version = "unknown"
    return f"mcap-python {mcap_version}; fuzzy_hdc_ros rosbag2-compatible writer"


@dataclass(frozen=True)
class _Run:
    """One :meth:`BagWriter.write_batch` call's messages as arrays."""

    data: Sequence[bytes]
    channels: np.ndarray  # uint16
    lengths: np.ndarray  # int64
    log_times: np.ndarray  # int64 ns
    publish_times: np.ndarray  # int64 ns


class _CountingFile:
    """A file wrapper that counts the bytes written through it (to see chunks go out)."""

    def __init__(self, fh: Any) -> None:
        self._fh = fh
        self.written = 0

    def write(self, data: bytes) -> int:
        n = self._fh.write(data)
        self.written += len(data)
        return n

    def tell(self) -> int:
        return self._fh.tell()

    def flush(self) -> None:
        self._fh.flush()

    def fileno(self) -> int:
        return self._fh.fileno()

    def close(self) -> None:
        self._fh.close()


def _as_profiles(qos: Any, latched: bool) -> list[QosProfile]:
    if qos is None:
        return [QosProfile.latched() if latched else QosProfile()]
    if isinstance(qos, QosProfile):
        return [qos]
    if isinstance(qos, list | tuple):
        return [q if isinstance(q, QosProfile) else QosProfile.from_rclpy(q) for q in qos]
    return [QosProfile.from_rclpy(qos)]


class BagWriter:
    """Write one MCAP bag. Thread-safe; use as a context manager or call :meth:`close`.

    ``on_error="raise"``: an I/O error raises :class:`BagWriteError` (and the writer is
    failed from then on; later writes raise again). ``on_error="drop"``: after the first I/O
    error the writer is failed (``failed``, ``error``), stops writing, never raises from
    :meth:`write` and counts the messages it drops in ``dropped``. Creating the file always
    raises BagWriteError when the path is unwritable.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compression: str = "zstd",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        chunk_interval: float | None = DEFAULT_CHUNK_INTERVAL,
        on_error: Literal["raise", "drop"] = "raise",
        fsync: bool = False,
        ros_distro: str = "jazzy",
        custom_data: dict[str, str] | None = None,
    ) -> None:
        from mcap.writer import CompressionType, Writer

        if compression not in COMPRESSIONS:
            raise BagError(f"unknown compression {compression!r} (choose from {COMPRESSIONS})")
        if chunk_size <= 0:
            raise BagError("chunk_size must be positive")
        if on_error not in ("raise", "drop"):
            raise BagError("on_error must be 'raise' or 'drop'")
        self.path = Path(path)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self._interval_ns = None if not chunk_interval else int(chunk_interval * 1e9)
        self._on_error = on_error
        self._fsync = fsync
        self._ros_distro = ros_distro
        self._custom_data = custom_data
        self._lock = threading.RLock()
        self._topics: dict[str, md.TopicRecord] = {}
        self._by_channel: dict[int, md.TopicRecord] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._start: int | None = None
        self._end: int | None = None
        self._chunk_t0: int | None = None
        self.failed = False
        self.closed = False
        self.error: BaseException | None = None
        self.dropped = 0
        self.written = 0
        try:
            fh = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagWriteError(f"cannot create bag {self.path}: {exc.strerror or exc}") from exc
        self._file = _CountingFile(fh)
        ctype = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[compression]
        self._mcap = Writer(self._file, chunk_size=self.chunk_size, compression=ctype)
        from fuzzy_hdc_ros.bag.framing import framer_for  # numba: imported on first use

        self._framer = framer_for(self._mcap)  # None: mcap's add_message per message
        try:
            self._mcap.start(profile="ros2", library=library_string())
            self._file.flush()
        except OSError as exc:
            self.failed, self.error = True, exc
            self._close_quietly()
            raise BagWriteError(f"cannot write bag {self.path}: {exc.strerror or exc}") from exc

    # ------------------------------------------------------------------ topics
    def add_topic(
        self,
        name: str,
        type_name: str,
        qos: Any = None,
        *,
        latched: bool = False,
        definition: tuple[str, str] | None = None,
        type_hash: str | None = None,
    ) -> int:
        """Register a topic; returns its channel id (the same id again for a known topic).

        ``qos``: a :class:`QosProfile`, an rclpy ``QoSProfile`` or a list of them (the
        offered profiles); default reliable/volatile keep-last 10, or transient-local depth 1
        when ``latched``. ``definition``: ``(encoding, text)`` when the type is not installed
        (the recorder copies it from elsewhere). Raises BagError for a type conflict or an
        uninstalled type without ``definition``.
        """
        type_name = msgdefs.normalize_type_name(type_name)
        with self._lock:
            if name in self._channels:
                if self._topics[name].type != type_name:
                    raise BagError(
                        f"topic {name} already has type {self._topics[name].type}, not {type_name}"
                    )
                return self._channels[name]
            if self.closed:
                raise BagError("bag writer is closed")
            encoding, text = definition or msgdefs.message_definition(type_name)
            thash = msgdefs.type_hash(type_name) if type_hash is None else type_hash
            profiles = _as_profiles(qos, latched)
            record = md.TopicRecord(name, type_name, profiles, thash)
            try:
                schema_id = self._schemas.get(type_name)
                if schema_id is None:
                    schema_id = self._mcap.register_schema(type_name, encoding, text.encode())
                    self._schemas[type_name] = schema_id
                channel_id = self._mcap.register_channel(
                    topic=name,
                    message_encoding="cdr",
                    schema_id=schema_id,
                    metadata={
                        "offered_qos_profiles": dump_profiles(profiles),
                        "topic_type_hash": thash,
                    },
                )
            except OSError as exc:
                self._io_error(exc)
                return -1
            self._topics[name] = record
            self._channels[name] = channel_id
            self._by_channel[channel_id] = record
            return channel_id

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> type name of the registered topics."""
        with self._lock:
            return {n: t.type for n, t in self._topics.items()}

    def message_counts(self) -> dict[str, int]:
        """Topic name -> messages written so far."""
        with self._lock:
            return {n: t.message_count for n, t in self._topics.items()}

    # ------------------------------------------------------------------ writing
    def write(
        self,
        topic: str,
        msg: Any,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> bool:
        """Write one message (an rclpy message object or its CDR bytes) through mcap's own
        ``add_message``; for many messages at once :meth:`write_batch` is several times
        faster (``python -m fuzzy_hdc_ros.bench bags``).

        A message object on an unknown topic registers the topic with default QoS; bytes
        need :meth:`add_topic` first. Returns False when the message was dropped (failed
        writer in ``drop`` mode).
        """
        if isinstance(msg, bytes | bytearray | memoryview):
            data = bytes(msg)
        else:
            from rclpy.serialization import serialize_message

            if topic not in self._channels:
                self.add_topic(topic, msgdefs.type_name_of(msg))
            data = serialize_message(msg)
        log_time = int(log_time_ns)
        pub_time = log_time if publish_time_ns is None else int(publish_time_ns)
        with self._lock:
            if self.failed:
                return self._failed_write(1) == 1
            if self.closed:
                raise BagError("bag writer is closed")
            channel = self._channels.get(topic)
            if channel is None:
                raise BagError(f"unknown topic {topic}: call add_topic first")
            try:
                self._add_one(channel, data, log_time, pub_time)
            except OSError as exc:
                self._io_error(exc)
                return False
            self._topics[topic].message_count += 1
            self._span(1, log_time, log_time)
            return True

    def write_batch(
        self,
        topics: Sequence[str],
        data: Sequence[bytes],
        log_times: Sequence[int] | np.ndarray,
        publish_times: Sequence[int] | np.ndarray | None = None,
    ) -> int:
        """Write serialized messages (CDR bytes; times in ns, publish time = log time when
        not given) in order under one lock; returns how many went in. Topics need
        :meth:`add_topic` first (BagError before anything is written otherwise). Same error
        rules as :meth:`write`. The fast path: a batch costs a few C-level calls per message
        and one compiled call per chunk it touches (:mod:`.framing`)."""
        n = len(data)
        logs = np.asarray(log_times, np.int64)
        pubs = logs if publish_times is None else np.asarray(publish_times, np.int64)
        if not len(topics) == len(logs) == len(pubs) == n:
            raise BagError("write_batch needs one topic, log time and publish time per message")
        if n == 0:
            return 0
        with self._lock:
            if self.failed:
                return self._failed_write(n)
            if self.closed:
                raise BagError("bag writer is closed")
            try:
                channels = np.fromiter(map(self._channels.__getitem__, topics), np.uint16, n)
            except KeyError as exc:
                raise BagError(f"unknown topic {exc.args[0]}: call add_topic first") from None
            lengths = np.fromiter(map(len, data), np.int64, n)
            run = _Run(data, channels, lengths, logs, pubs)
            done = 0
            try:
                while done < n:
                    done = self._write_run(run, done)
            except OSError as exc:
                self._count(channels[:done], logs[:done])
                self._io_error(exc, lost=n - done)
                return done
            self._count(channels, logs)
            return n

    def _write_run(self, run: _Run, i: int) -> int:
        """Write messages from ``i`` on up to the one that closes the open chunk (for its
        size, or for spanning ``chunk_interval``); returns the index after the last one."""
        framer, logs = self._framer, run.log_times
        if framer is None:
            c, t, p = int(run.channels[i]), int(logs[i]), int(run.publish_times[i])
            self._add_one(c, bytes(run.data[i]), t, p)
            return i + 1
        j = i + framer.size_limit(run.lengths[i:])
        by_time = False
        if self._interval_ns is not None:
            t0, s = self._chunk_t0, i
            if t0 is None:  # this message opens the chunk
                t0, s = int(logs[i]), i + 1
            hits = np.flatnonzero(logs[s:j] >= t0 + self._interval_ns)
            if hits.size:
                j, by_time = s + int(hits[0]) + 1, True
        before = self._file.written
        framer.add(
            b"".join(run.data[i:j]),
            run.lengths[i:j],
            run.channels[i:j],
            logs[i:j],
            run.publish_times[i:j],
        )
        self._after_add(before, by_time, int(logs[i]))
        return j

    def _add_one(self, channel: int, data: bytes, log_time: int, pub_time: int) -> None:
        """One message through mcap's ``add_message`` (which closes a full chunk itself)."""
        t0, interval = self._chunk_t0, self._interval_ns
        by_time = t0 is not None and interval is not None and log_time - t0 >= interval
        before = self._file.written
        self._mcap.add_message(channel, log_time, data, pub_time)
        self._after_add(before, by_time, log_time)

    def _after_add(self, before: int, by_time: bool, first_log_time: int) -> None:
        """After adding messages: push a chunk that went out (full) to the OS, or close the
        chunk that now spans ``chunk_interval``, or start timing a chunk just opened."""
        if self._file.written != before:
            self._chunk_t0 = None
            self._sync()
        elif by_time:
            self._mcap.flush()
            self._chunk_t0 = None
            self._sync()
        elif self._chunk_t0 is None:
            self._chunk_t0 = first_log_time

    def _count(self, channels: np.ndarray, log_times: np.ndarray) -> None:
        """Book messages that went in: per-topic counts and the time span."""
        if not len(channels):
            return
        counts = np.bincount(channels)
        for channel in np.flatnonzero(counts).tolist():
            self._by_channel[channel].message_count += int(counts[channel])
        self._span(len(channels), int(log_times.min()), int(log_times.max()))

    def _span(self, n: int, lo: int, hi: int) -> None:
        self.written += n
        if self._start is None or lo < self._start:
            self._start = lo
        if self._end is None or hi > self._end:
            self._end = hi

    def write_many(self, items: Iterable[tuple[str, Any, int, int | None]]) -> int:
        """Write ``(topic, msg, log_time_ns, publish_time_ns)`` items; returns how many went in."""
        return sum(1 for topic, msg, t, p in items if self.write(topic, msg, t, p))

    def flush(self) -> None:
        """Close the open chunk and push everything to the OS (smaller chunks if used often)."""
        with self._lock:
            if self.failed or self.closed:
                return
            try:
                self._mcap.flush()
                self._chunk_t0 = None
                self._sync()
            except OSError as exc:
                self._io_error(exc)

    def _sync(self) -> None:
        self._file.flush()
        if self._fsync:
            import os

            os.fsync(self._file.fileno())

    def _failed_write(self, n: int) -> int:
        self.dropped += n
        if self._on_error == "raise":
            raise BagWriteError(f"bag {self.path} is not writable any more: {self.error}")
        return 0

    def _io_error(self, exc: OSError, lost: int = 1) -> None:
        self.failed, self.error = True, exc
        self.dropped += lost
        self._close_quietly()
        text = f"writing bag {self.path} failed: {exc.strerror or exc}"
        if self._on_error == "raise":
            raise BagWriteError(text) from exc
        warnings.warn(text + "; further messages are dropped", RuntimeWarning, stacklevel=3)

    def _close_quietly(self) -> None:
        with contextlib.suppress(OSError):
            self._file.close()

    # ------------------------------------------------------------------ closing
    def serialized_metadata(self) -> str:
        """The ``serialized_metadata`` YAML for the messages written so far."""
        with self._lock:
            return md.serialize(
                file_name=self.path.name,
                topics=list(self._topics.values()),
                start_ns=self._start,
                end_ns=self._end,
                ros_distro=self._ros_distro,
                custom_data=self._custom_data,
            )

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record and the summary, and close the file.

        Idempotent. A failed writer only closes its file (raises nothing in ``drop`` mode).
        """
        with self._lock:
            if self.closed:
                return
            self.closed = True
            if self.failed:
                self._close_quietly()
                return
            try:
                meta = {"serialized_metadata": self.serialized_metadata()}
                self._mcap.add_metadata("rosbag2", meta)
                self._mcap.finish()
                self._sync()
                self._file.close()
            except OSError as exc:
                self.failed, self.error = True, exc
                self._close_quietly()
                if self._on_error == "raise":
                    raise BagWriteError(
                        f"finishing bag {self.path} failed: {exc.strerror or exc}"
                    ) from exc
                warnings.warn(
                    f"finishing bag {self.path} failed: {exc}", RuntimeWarning, stacklevel=2
                )

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
