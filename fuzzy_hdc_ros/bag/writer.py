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
import struct
import threading
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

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


#: a Message record's fixed part: opcode, record length, channel id, sequence, log and
#: publish time (little endian, as mcap's RecordBuilder writes it)
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")


def _fast_add_message(writer: Any) -> Any:
    """``Writer.add_message`` in a few Python operations instead of about forty (the mcap
    version pinned in requirements.txt, chunked writing): the same statistics, chunk
    message index and Message record bytes, then mcap's own chunk check. None (use
    ``add_message``) when the writer's internals are not the expected ones.
    ``test_bag_format.py`` checks that the file is byte-identical."""
    try:
        from mcap.opcode import Opcode
        from mcap.records import MessageIndex

        stats = writer._Writer__statistics
        chunk = writer._Writer__chunk_builder
        maybe_finalize = writer._Writer__maybe_finalize_chunk
        chunk_size = int(writer._Writer__chunk_size)
        _ = (chunk.record_writer._buffer, chunk.message_indices, chunk.num_messages)
        _ = (stats.message_count, stats.channel_message_counts, stats.message_end_time)
    except (AttributeError, ImportError):
        return None
    if chunk is None:
        return None
    opcode, head = int(Opcode.MESSAGE), _MESSAGE_HEAD.pack

    def add_message(channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = chunk.message_indices[channel_id] = MessageIndex(
                channel_id=channel_id, records=[]
            )
        buf = chunk.record_writer._buffer
        index.records.append((log_time, buf.tell()))
        chunk.num_messages += 1
        buf.write(head(opcode, 22 + len(data), channel_id, 0, log_time, publish_time) + data)
        if buf.tell() > chunk_size:  # mcap's __maybe_finalize_chunk test (chunk.count)
            maybe_finalize()

    return add_message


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
        self._add = _fast_add_message(self._mcap) or self._mcap.add_message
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
        """Write one message (an rclpy message object or its CDR bytes).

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
            return self._write_locked(topic, data, log_time, pub_time)

    def write_serialized(self, items: Iterable[tuple[str, bytes, int, int]]) -> int:
        """Write ``(topic, cdr_bytes, log_time_ns, publish_time_ns)`` items under one lock
        (a recorder thread's batch); returns how many went in. Same rules as :meth:`write`."""
        n = 0
        with self._lock:
            for topic, data, log_time, pub_time in items:
                n += self._write_locked(topic, data, log_time, pub_time)
        return n

    def _write_locked(self, topic: str, data: bytes, log_time: int, pub_time: int) -> bool:
        if self.failed:
            return self._failed_write()
        if self.closed:
            raise BagError("bag writer is closed")
        channel_id = self._channels.get(topic)
        if channel_id is None:
            raise BagError(f"unknown topic {topic}: call add_topic first")
        before = self._file.written
        try:
            self._add(channel_id, log_time, data, pub_time)
            if self._file.written != before:  # a chunk went out: push it to the OS
                self._chunk_t0 = None
                self._sync()
            elif self._chunk_t0 is None:
                self._chunk_t0 = log_time
            elif self._interval_ns is not None and log_time - self._chunk_t0 >= self._interval_ns:
                self._mcap.flush()
                self._chunk_t0 = None
                self._sync()
        except OSError as exc:
            self._io_error(exc)
            return False
        self._topics[topic].message_count += 1
        self.written += 1
        if self._start is None or log_time < self._start:
            self._start = log_time
        if self._end is None or log_time > self._end:
            self._end = log_time
        return True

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

    def _failed_write(self) -> bool:
        self.dropped += 1
        if self._on_error == "raise":
            raise BagWriteError(f"bag {self.path} is not writable any more: {self.error}")
        return False

    def _io_error(self, exc: OSError) -> None:
        self.failed, self.error = True, exc
        self.dropped += 1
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
