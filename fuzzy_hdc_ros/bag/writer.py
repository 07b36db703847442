"""``BagWriter``: wraps mcap's ``Writer`` (public API only), not rosbags' ``rosbag2.Writer``,
because rosbags' writer has no publish time, ``topic_type_hash``, CRCs or chunks closed by time.

Added here is the rosbag2 meaning (profile ``ros2``, ``ros2msg`` schemas from :mod:`.msgdefs`,
``cdr`` channels with ``offered_qos_profiles`` and ``topic_type_hash``, the ``rosbag2``
metadata record and ``metadata.yaml``), chunks closed by size or by ``chunk_interval`` of log
time and sent to the OS at once, and :class:`TrackedFile`, which follows the record framing of
what mcap writes so that ``flushed`` is what a reader finds, also after a partial write
(docs/BAGS.md says why and what is tested).
"""

from __future__ import annotations

import contextlib
import errno
import os
import threading
import warnings
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fuzzy_hdc_ros.bag import layout, msgdefs
from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.catalog import PROGRESS
from fuzzy_hdc_ros.bag.errors import BagError, BagExistsError, BagWriteError
from fuzzy_hdc_ros.bag.qos import QosProfile, dump_profiles

#: libmcap's default chunk size, which rosbag2 uses
DEFAULT_CHUNK_SIZE = 768 * 1024
DEFAULT_CHUNK_INTERVAL = 1.0
#: rosbag2_storage_mcap (Jazzy) writes uncompressed chunks unless a preset or config says so
DEFAULT_COMPRESSION = "none"
COMPRESSIONS = ("zstd", "lz4", "none")
_CHUNK, _FOOTER, _MAGIC_SIZE = 6, 2, 8


class TrackedFile:
    """The bag file for mcap's ``Writer``, unbuffered: counts the bytes that reached it and
    reads the record headers going through, to know when a chunk record is in the file."""

    def __init__(self, path: Path, overwrite: bool) -> None:
        self.raw = open(path, "wb" if overwrite else "xb", buffering=0)  # noqa: SIM115
        self.position = 0  # bytes that reached the file
        self.attempted = 0  # bytes handed to write (mcap's offsets)
        self._next = _MAGIC_SIZE  # offset of the next record header
        self._head = bytearray()
        self._done = False
        self._chunks: deque[tuple[int, int]] = deque()  # (record end, messages) not in file
        #: messages of the chunk that a write now would close (set before each call)
        self.closing = 0
        self.chunks_seen = 0
        self.messages_in_file = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        self._follow(view)
        done = 0
        while done < len(view):
            n = self.raw.write(view[done:])  # a partial write, then OSError (full disk)
            if not n:
                raise OSError(errno.EIO, f"writing {self.raw.name} made no progress")
            done += n
            self.position += n
            while self._chunks and self._chunks[0][0] <= self.position:
                self.messages_in_file += self._chunks.popleft()[1]
        return done

    def _follow(self, data: memoryview) -> None:
        """Read the record headers in ``data`` (the stream from ``attempted`` on)."""
        start = self.attempted
        end = self.attempted = start + len(data)
        pos = self._next
        while not self._done and pos + len(self._head) < end:
            i = pos + len(self._head) - start
            self._head += data[i : i + 9 - len(self._head)]
            if len(self._head) < 9:
                break
            op, length = self._head[0], int.from_bytes(self._head[1:9], "little")
            self._head.clear()
            pos += 9 + length
            if op == _CHUNK:
                self._chunks.append((pos, self.closing))
                self.chunks_seen += 1
            elif op == _FOOTER:
                self._done = True
        self._next = pos

    def tell(self) -> int:
        return self.attempted

    def flush(self) -> None:
        """Nothing is buffered."""

    def close(self) -> None:
        self.raw.close()


@dataclass
class _Topic:
    """A registered topic: its channel, its ``topic_metadata`` entry and its count."""

    channel: int
    metadata: dict[str, Any]
    count: int = 0


def _as_profiles(qos: Any, latched: bool) -> list[QosProfile]:
    if qos is None:
        return [QosProfile.latched() if latched else QosProfile()]
    qos = qos if isinstance(qos, list | tuple) else [qos]
    return [q if isinstance(q, QosProfile) else QosProfile.from_rclpy(q) for q in qos]


def _reason(exc: OSError) -> str:
    return str(exc.strerror or exc)


class BagWriter:
    """Write one MCAP bag. Thread-safe; use as a context manager or call :meth:`close`.

    ``overwrite=False`` refuses an existing file (:class:`BagExistsError`), as ``ros2 bag
    record`` does. ``on_error="raise"``: an I/O error raises :class:`BagWriteError` (and the
    writer is failed from then on; later writes raise again). ``on_error="drop"``: after the
    first I/O error the writer is failed (``failed``, ``error``), stops writing, never raises
    from the writes and counts the messages it refuses in ``dropped``. Creating the file
    always raises BagWriteError when the path is unwritable.

    Counters: ``written`` messages were accepted; ``flushed`` of them are in chunks that are
    completely in the file (what a reader finds, also after a write error); ``pending`` wait in
    the open chunk; ``lost`` were accepted but can no longer reach the file (after an error).

    ``metadata_file``: also write this ``metadata.yaml`` when the bag is closed and finalized
    (:func:`open_bag` sets it for a bag directory).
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
        from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

        if compression not in COMPRESSIONS:
            raise BagError(f"unknown compression {compression!r} (choose from {COMPRESSIONS})")
        if chunk_size <= 0:
            raise BagError("chunk_size must be positive")
        if on_error not in ("raise", "drop"):
            raise BagError("on_error must be 'raise' or 'drop'")
        self.path, self.compression, self.chunk_size = Path(path), compression, int(chunk_size)
        self.metadata_file = None if metadata_file is None else Path(metadata_file)
        self._on_error, self._fsync = on_error, fsync
        self._ros_distro, self._custom_data = ros_distro, custom_data
        self._interval = int(chunk_interval * 1e9) if chunk_interval else None
        self._lock = threading.RLock()
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._start: int | None = None
        self._end: int | None = None
        self._open = 0  # messages in the open chunk
        self._t0: int | None = None  # log time of the open chunk's first message
        self.failed = self.closed = False
        self.error: BaseException | None = None
        self.dropped = self.written = 0
        self._progress_mark: tuple[int, int] | None = None
        try:
            self.file = TrackedFile(self.path, overwrite)
        except FileExistsError as exc:
            raise BagExistsError(f"bag {self.path} exists already; not overwriting it") from exc
        except OSError as exc:
            raise BagWriteError(f"cannot create bag {self.path}: {_reason(exc)}") from exc
        ctype = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
        self._mcap = Writer(
            self.file,  # type: ignore[arg-type]
            chunk_size=self.chunk_size,
            compression=ctype.get(compression, CompressionType.NONE),
            enable_data_crcs=True,
        )
        try:
            self._mcap.start("ros2", f"{LIBRARY_IDENTIFIER}; fuzzy_hdc_ros")
        except OSError as exc:
            self.file.close()
            if not overwrite:  # the file is ours, and holds not even a header
                self.path.unlink(missing_ok=True)
            raise BagWriteError(f"cannot create bag {self.path}: {_reason(exc)}") from exc

    # ------------------------------------------------------------------ counters
    @property
    def flushed(self) -> int:
        """Messages in chunks that are completely in the file."""
        return self.file.messages_in_file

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
        when ``latched``. ``definition``: ``(encoding, text)`` instead of the installed one
        (reindex copies it). BagError for a type conflict or a type without definition.
        """
        type_name = msgdefs.normalize_type_name(type_name)
        with self._lock:
            known = self._topics.get(name)
            if known is not None:
                if known.metadata["type"] != type_name:
                    was = known.metadata["type"]
                    raise BagError(f"topic {name} already has type {was}, not {type_name}")
                return known.channel
            if self.closed:
                raise BagError("bag writer is closed")
            encoding, text = definition or msgdefs.message_definition(type_name)
            thash = msgdefs.type_hash(type_name) if type_hash is None else type_hash
            profiles = _as_profiles(qos, latched)
            try:
                schema = self._schemas.get(type_name)
                if schema is None:
                    schema = self._mcap.register_schema(type_name, encoding, text.encode())
                    self._schemas[type_name] = schema
                meta = {"offered_qos_profiles": dump_profiles(profiles), "topic_type_hash": thash}
                channel = self._mcap.register_channel(name, "cdr", schema, meta)
            except OSError as exc:
                self._io_error(exc)
                return -1
            self._topics[name] = _Topic(
                channel,
                {
                    "name": name,
                    "type": type_name,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [q.to_yaml_node() for q in profiles],
                    "type_description_hash": thash,
                },
            )
            return channel

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> type name of the registered topics."""
        with self._lock:
            return {n: t.metadata["type"] for n, t in self._topics.items()}

    def message_counts(self) -> dict[str, int]:
        """Topic name -> messages accepted so far."""
        with self._lock:
            return {n: t.count for n, t in self._topics.items()}

    # ------------------------------------------------------------------ writing
    def write(
        self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> bool:
        """Write one message (an rclpy message object or its CDR bytes). A message object on
        an unknown topic registers the topic with default QoS; bytes need :meth:`add_topic`
        first. Returns False when the message was dropped (a failed writer in ``drop``
        mode)."""
        if not isinstance(msg, bytes | bytearray | memoryview):
            from fuzzy_hdc_ros.bag.rclpy_serialization import serialize

            if topic not in self._topics:
                self.add_topic(topic, msgdefs.type_name_of(msg))
            msg = serialize(msg)
        log = int(log_time_ns)
        pub = log if publish_time_ns is None else int(publish_time_ns)
        return self._write((topic,), (msg,), (log,), (pub,)) == 1

    def write_batch(
        self,
        topics: Sequence[str],
        data: Sequence[bytes | memoryview],
        log_times: Sequence[int] | np.ndarray,
        publish_times: Sequence[int] | np.ndarray | None = None,
    ) -> int:
        """Write serialized messages (CDR bytes; times in ns, publish time = log time when
        not given) in order under one lock; returns how many were accepted. Topics need
        :meth:`add_topic` first (BagError before anything is written otherwise). Same error
        rules as :meth:`write`."""
        logs = np.asarray(log_times, np.int64).tolist()
        pubs = logs if publish_times is None else np.asarray(publish_times, np.int64).tolist()
        if not len(topics) == len(logs) == len(pubs) == len(data):
            raise BagError("write_batch needs one topic, log time and publish time per message")
        return self._write(topics, data, logs, pubs) if data else 0

    def _write(
        self, topics: Sequence[str], data: Sequence[Any], logs: Sequence[int], pubs: Sequence[int]
    ) -> int:
        with self._lock:
            if self.failed:
                return self._failed_write(len(data))
            if self.closed:
                raise BagError("bag writer is closed")
            try:
                targets = [self._topics[t] for t in topics]
            except KeyError as exc:
                raise BagError(f"unknown topic {exc.args[0]}: call add_topic first") from None
            before = self.written
            try:
                for t, d, log, pub in zip(targets, data, logs, pubs, strict=True):
                    self._add(t, d, log, pub)
            except OSError as exc:
                self._io_error(exc, refused=len(data) - (self.written - before))
            return self.written - before

    def _add(self, topic: _Topic, data: bytes | memoryview, log: int, pub: int) -> None:
        """One message through ``Writer.add_message`` (which closes a full chunk itself);
        then close the chunk if it now spans ``chunk_interval``."""
        f = self.file
        f.closing, seen = self._open + 1, f.chunks_seen
        try:
            self._mcap.add_message(topic.channel, log, data, pub)  # type: ignore[arg-type]
        except OSError:
            if f.messages_in_file > self.written:  # its chunk reached the file after all
                self._book(topic, log)
            raise
        self._book(topic, log)
        self._open += 1
        if f.chunks_seen != seen:
            self._chunk_closed()
        elif self._t0 is None:
            self._t0 = log
        elif self._interval is not None and log - self._t0 >= self._interval:
            self._close_chunk()

    def _book(self, topic: _Topic, log: int) -> None:
        topic.count += 1
        self.written += 1
        if self._start is None or log < self._start:
            self._start = log
        if self._end is None or log > self._end:
            self._end = log

    def _close_chunk(self) -> None:
        self.file.closing, seen = self._open, self.file.chunks_seen
        self._mcap.flush()
        if self.file.chunks_seen != seen:
            self._chunk_closed()

    def _chunk_closed(self) -> None:
        self._open, self._t0 = 0, None
        if self._fsync:
            os.fsync(self.file.raw.fileno())

    def flush(self) -> None:
        """Close the open chunk and push it to the OS (smaller chunks if used often)."""
        with self._lock:
            if not (self.failed or self.closed):
                try:
                    self._close_chunk()
                except OSError as exc:
                    self._io_error(exc, refused=0)

    def _failed_write(self, n: int) -> int:
        self.dropped += n
        if self._on_error == "raise":
            raise BagWriteError(f"bag {self.path} is not writable any more: {self.error}")
        return 0

    def _io_error(self, exc: OSError, refused: int = 1, doing: str = "writing") -> None:
        self.failed, self.error = True, exc
        self.dropped += refused
        with contextlib.suppress(OSError):
            self.file.close()
        text = f"{doing} bag {self.path} failed: {_reason(exc)}"
        if self._on_error == "raise":
            raise BagWriteError(text) from exc
        more = "; further messages are dropped" if doing == "writing" else ""
        warnings.warn(text + more, RuntimeWarning, stacklevel=4)

    def write_progress(self) -> None:
        """Write a ``fuzzy_hdc.progress`` metadata record now, outside the open chunk:
        the messages accepted so far and the log time of the last one. After a kill it
        says how far the writer had got, where the chunks still open are lost
        (:func:`~.catalog.progress`). Nothing when no message came since the last one."""
        with self._lock:
            if self.closed or self.failed or self._end is None:
                return
            mark = (self.written, self._end)
            if mark == self._progress_mark:
                return
            self._progress_mark = mark
            try:
                self._mcap.add_metadata(
                    PROGRESS, {"accepted": str(self.written), "last_log_time_ns": str(self._end)}
                )
            except OSError as exc:
                self._io_error(exc, refused=0)

    # ------------------------------------------------------------------ closing
    def _metadata(self) -> dict[str, Any]:
        with self._lock:
            return md.build(
                file_name=self.path.name,
                topics=[
                    {"topic_metadata": t.metadata, "message_count": t.count}
                    for t in self._topics.values()
                ],
                start_ns=self._start,
                end_ns=self._end,
                ros_distro=self._ros_distro,
                custom_data=self._custom_data,
            )

    def update_custom_data(self, entries: dict[str, str]) -> None:
        """Add or replace ``custom_data`` entries of the metadata written at :meth:`close`
        (what is known only at the end of a recording, such as an error estimate)."""
        with self._lock:
            self._custom_data = {**(self._custom_data or {}), **entries}

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record and the summary, and close the file.

        Idempotent. A failed writer only closes its file (raises nothing in ``drop`` mode).
        """
        with self._lock:
            if self.closed:
                return
            self.closed = True
            if self.failed:
                with contextlib.suppress(OSError):
                    self.file.close()
                return
            try:
                node = self._metadata()
                self._mcap.add_metadata("rosbag2", {"serialized_metadata": md.dump(node)})
                self.file.closing = self._open
                self._mcap.finish()
                if self._fsync:
                    os.fsync(self.file.raw.fileno())
                self.file.close()
                if self.metadata_file is not None:
                    layout.write_metadata_file(self.metadata_file, node)
            except OSError as exc:
                self._io_error(exc, refused=0, doing="finishing")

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
