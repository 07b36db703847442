"""``BagWriter``: MCAP bags as rosbag2's MCAP storage plugin (Jazzy) writes them.

The rosbag2 meaning lives here: profile ``ros2``; one ``ros2msg`` schema per type (definition
with its dependencies, :mod:`.msgdefs`); ``cdr`` channels with metadata
``offered_qos_profiles`` and ``topic_type_hash``; log time = receive time, publish time =
source time (ns); at close the ``rosbag2`` metadata record with ``serialized_metadata``
(version 9, :mod:`.metadata`) and, for a bag directory, its ``metadata.yaml``
(:func:`open_bag`). Chunks are uncompressed by default, as the Jazzy plugin writes them. The
MCAP file itself (chunks, indexes, statistics, what reached
the disk) is :class:`~.sink.McapSink`.

Crash safety: every chunk goes to the OS as soon as it is closed, and a chunk is closed when it
reaches ``chunk_size`` bytes or spans ``chunk_interval`` seconds of log time. After a SIGKILL
the reader recovers every closed chunk (and ``fuzzy-hdc reindex`` finalizes the file), so at
most the open chunk is lost: at most ``chunk_size`` bytes and ``chunk_interval`` s of data.
"""

from __future__ import annotations

import contextlib
import threading
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fuzzy_hdc_ros.bag import layout, msgdefs, yamlcpp
from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.errors import BagError, BagExistsError, BagWriteError
from fuzzy_hdc_ros.bag.qos import QosProfile, dump_profiles
from fuzzy_hdc_ros.bag.sink import COMPRESSIONS, McapSink

#: libmcap's default chunk size, which rosbag2 uses
DEFAULT_CHUNK_SIZE = 768 * 1024
DEFAULT_CHUNK_INTERVAL = 1.0
#: rosbag2_storage_mcap (Jazzy) writes uncompressed chunks unless a preset or config says so
DEFAULT_COMPRESSION = "none"
PROFILE = "ros2"


def library_string() -> str:
    """The MCAP header ``library`` (rosbag2 writes ``libmcap <version>``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        mcap_version = version("mcap")
    except PackageNotFoundError:
        mcap_version = "unknown"
    return f"mcap-python {mcap_version}; fuzzy_hdc_ros rosbag2-compatible writer"


def _as_profiles(qos: Any, latched: bool) -> list[QosProfile]:
    if qos is None:
        return [QosProfile.latched() if latched else QosProfile()]
    if isinstance(qos, QosProfile):
        return [qos]
    if isinstance(qos, list | tuple):
        return [q if isinstance(q, QosProfile) else QosProfile.from_rclpy(q) for q in qos]
    return [QosProfile.from_rclpy(qos)]


def _reason(exc: OSError) -> str:
    return str(exc.strerror or exc)


class BagWriter:
    """Write one MCAP bag. Thread-safe; use as a context manager or call :meth:`close`.

    ``overwrite=False`` (the default) refuses an existing file with
    :class:`~.errors.BagExistsError`, as ``ros2 bag record`` does. ``on_error="raise"``: an
    I/O error raises :class:`BagWriteError` (and the writer is failed from then on; later
    writes raise again). ``on_error="drop"``: after the first I/O error the writer is failed
    (``failed``, ``error``), stops writing, never raises from :meth:`write` and counts the
    messages it refuses in ``dropped``. Creating the file always raises BagWriteError when the
    path is unwritable.

    Counters: ``written`` messages were accepted; ``flushed`` of them are in chunks that are
    completely in the file (what a reader finds, also after a write error); ``pending`` wait in
    the open chunk; ``lost`` were accepted but can no longer reach the file (after an error).

    ``metadata_file``: also write this ``metadata.yaml`` (rosbag2's bag directory) when the bag
    is closed and finalized; :func:`open_bag` sets it for a directory name.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compression: str = DEFAULT_COMPRESSION,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        chunk_interval: float | None = DEFAULT_CHUNK_INTERVAL,
        on_error: Literal["raise", "drop"] = "raise",
        fsync: bool = False,
        overwrite: bool = False,
        ros_distro: str = "jazzy",
        custom_data: dict[str, str] | None = None,
        metadata_file: str | Path | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"unknown compression {compression!r} (choose from {COMPRESSIONS})")
        if chunk_size <= 0:
            raise BagError("chunk_size must be positive")
        if on_error not in ("raise", "drop"):
            raise BagError("on_error must be 'raise' or 'drop'")
        self.path = Path(path)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self._on_error = on_error
        self._ros_distro = ros_distro
        self._custom_data = custom_data
        self.metadata_file = None if metadata_file is None else Path(metadata_file)
        self._lock = threading.RLock()
        self._topics: dict[str, md.TopicRecord] = {}
        self._by_channel: dict[int, md.TopicRecord] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._start: int | None = None
        self._end: int | None = None
        self.failed = False
        self.closed = False
        self.error: BaseException | None = None
        self.dropped = 0
        self.written = 0
        try:
            self.sink = McapSink(
                self.path,
                profile=PROFILE,
                library=library_string(),
                compression=compression,
                chunk_size=self.chunk_size,
                chunk_interval=chunk_interval,
                fsync=fsync,
                overwrite=overwrite,
            )
        except FileExistsError as exc:
            raise BagExistsError(f"bag {self.path} exists already; not overwriting it") from exc
        except OSError as exc:
            raise BagWriteError(f"cannot create bag {self.path}: {_reason(exc)}") from exc

    # ------------------------------------------------------------------ counters
    @property
    def flushed(self) -> int:
        """Messages in chunks that are completely in the file."""
        return self.sink.messages_in_file

    @property
    def pending(self) -> int:
        """Accepted messages that wait in the open chunk (0 once closed or failed)."""
        return 0 if self.failed or self.closed else self.written - self.flushed

    @property
    def lost(self) -> int:
        """Accepted messages that can no longer reach the file (after a write error)."""
        return self.written - self.flushed if self.failed else 0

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
                    schema_id = self.sink.register_schema(type_name, encoding, text.encode())
                    self._schemas[type_name] = schema_id
                channel_id = self.sink.register_channel(
                    name,
                    "cdr",
                    schema_id,
                    {"offered_qos_profiles": dump_profiles(profiles), "topic_type_hash": thash},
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
        """Topic name -> messages accepted so far."""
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
        ``add_message``; :meth:`write_batch` costs less per message
        (``python -m fuzzy_hdc_ros.bench bags``).

        A message object on an unknown topic registers the topic with default QoS; bytes
        need :meth:`add_topic` first. Returns False when the message was dropped (failed
        writer in ``drop`` mode).
        """
        if isinstance(msg, bytes | bytearray | memoryview):
            data = bytes(msg)
        else:
            from fuzzy_hdc_ros.bag.rclpy_serialization import serialize

            if topic not in self._channels:
                self.add_topic(topic, msgdefs.type_name_of(msg))
            data = serialize(msg)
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
                self.sink.add(channel, data, log_time, pub_time)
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
        not given) in order under one lock; returns how many were accepted. Topics need
        :meth:`add_topic` first (BagError before anything is written otherwise). Same error
        rules as :meth:`write`. Framed in bulk (:mod:`.framing`) where mcap allows it."""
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
            before = self.sink.accepted
            try:
                self.sink.add_run(data, channels, logs, pubs)
            except OSError as exc:
                done = self.sink.accepted - before
                self._count(channels[:done], logs[:done])
                self._io_error(exc, refused=n - done)
                return done
            self._count(channels, logs)
            return n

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

    def flush(self) -> None:
        """Close the open chunk and push it to the OS (smaller chunks if used often)."""
        with self._lock:
            if self.failed or self.closed:
                return
            try:
                self.sink.flush()
            except OSError as exc:
                self._io_error(exc, refused=0)

    def _failed_write(self, n: int) -> int:
        self.dropped += n
        if self._on_error == "raise":
            raise BagWriteError(f"bag {self.path} is not writable any more: {self.error}")
        return 0

    def _io_error(self, exc: OSError, refused: int = 1) -> None:
        self.failed, self.error = True, exc
        self.dropped += refused
        self._close_quietly()
        text = f"writing bag {self.path} failed: {_reason(exc)}"
        if self._on_error == "raise":
            raise BagWriteError(text) from exc
        warnings.warn(text + "; further messages are dropped", RuntimeWarning, stacklevel=3)

    def _close_quietly(self) -> None:
        with contextlib.suppress(OSError):
            self.sink.close()

    # ------------------------------------------------------------------ closing
    def _metadata(self) -> dict[str, Any]:
        with self._lock:
            return md.build(
                file_name=self.path.name,
                topics=list(self._topics.values()),
                start_ns=self._start,
                end_ns=self._end,
                ros_distro=self._ros_distro,
                custom_data=self._custom_data,
            )

    def serialized_metadata(self) -> str:
        """The ``serialized_metadata`` YAML for the messages written so far."""
        return yamlcpp.dump(self._metadata())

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
                node = self._metadata()
                self.sink.add_metadata("rosbag2", {"serialized_metadata": yamlcpp.dump(node)})
                self.sink.finish()
                if self.metadata_file is not None:
                    layout.write_metadata_file(self.metadata_file, node)
            except OSError as exc:
                self.failed, self.error = True, exc
                self._close_quietly()
                text = f"finishing bag {self.path} failed: {_reason(exc)}"
                if self._on_error == "raise":
                    raise BagWriteError(text) from exc
                warnings.warn(text, RuntimeWarning, stacklevel=2)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_bag(name: str | Path, *, overwrite: bool = False, **options: Any) -> BagWriter:
    """A writer for ``name``: ``FILE.mcap`` is one file; any other name is rosbag2's bag
    directory ``NAME/`` with ``NAME/NAME_0.mcap`` and, once closed, ``NAME/metadata.yaml``
    (:mod:`.layout`). ``options`` are :class:`BagWriter`'s. An existing bag is refused
    (:class:`BagExistsError`) unless ``overwrite``."""
    tgt = layout.target(name)
    if tgt.directory is None:
        return BagWriter(tgt.mcap, overwrite=overwrite, **options)
    created = not tgt.shown.exists()
    layout.prepare(tgt, overwrite)
    try:
        return BagWriter(tgt.mcap, metadata_file=tgt.metadata_path, overwrite=True, **options)
    except BagError:
        if created:
            with contextlib.suppress(OSError):
                tgt.shown.rmdir()
        raise
