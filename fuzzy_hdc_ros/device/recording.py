"""Recording the node's inputs and outputs to MCAP with :class:`BagWriter` (drop mode).

The bag's ``custom_data`` (keys below, all strings) holds what an offline re-simulation
needs; the same JSON goes to the latched ``model_config`` topic at start, at every reset
and at every accepted parameter change, with the tick index from which it holds.

Re-simulation, tick by tick: build the stepper from ``fuzzy_hdc.config`` (model,
parameters, K, choice, thresholds, dt, method, initial state), then for the i-th
``applied_valve_voltage`` message (and the i-th ``applied_disturbance_force`` for models
with a force input) call ``stepper.advance_held(substeps_per_tick, [U_i, F_i])``; after
every ``publish_every``-th tick the next bounds message of each state follows. All messages
of one tick share one log time; a ``model_config`` message with ``event: reset`` restarts
the stepper from its initial state at its ``tick`` (tick counter since that reset).

At close, :func:`final_data` adds what is known only then (the attainable set's error
estimate, ``fuzzy_hdc.error_estimate``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import pickle
import site
import subprocess
import sys
import threading
from collections import deque
from collections.abc import Sequence
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device import recorder_process as process
from fuzzy_hdc_ros.device.config import Config
from fuzzy_hdc_ros.device.thread_names import name_os_thread
from fuzzy_hdc_ros.errors import InvalidInputError

#: custom_data keys (strings) for the re-simulation
KEYS = (
    "fuzzy_hdc.model",
    "fuzzy_hdc.alpha_levels",
    "fuzzy_hdc.choice",
    "fuzzy_hdc.dt",
    "fuzzy_hdc.tick_period",
    "fuzzy_hdc.substeps_per_tick",
    "fuzzy_hdc.publish_every",
    "fuzzy_hdc.initial_state",
    "fuzzy_hdc.parameters",
    "fuzzy_hdc.config",
)
#: written at the end of a recording (:func:`final_data`)
FINAL_KEYS = ("fuzzy_hdc.error_estimate",)


def check_record_path(path: str) -> None:
    """InvalidInputError (one line) when ``record_path`` can never become a bag file: a
    directory, or an existing file that is not a regular one (``/dev/null``, a FIFO, a
    socket). An existing regular file is the writer's case (``record_overwrite``)."""
    if not path:
        return
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(
            f"record_path {path} is a directory: give a file name for the bag, e.g. "
            f"{p / 'run.mcap'}"
        )
    if p.exists() and not p.is_file():
        raise InvalidInputError(
            f"record_path {path} is not a regular file (a device, pipe or socket): give a "
            "path for a new .mcap file"
        )


def config_json(cfg: Config, event: str, tick: int) -> dict[str, Any]:
    """The re-simulation description of ``cfg`` (JSON-serializable)."""
    vals = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in cfg.values.items()}
    return {
        "event": event,
        "tick": int(tick),
        "model": cfg.model.name,
        "state_names": list(cfg.model.state_names),
        "inputs": list(cfg.model.inputs),
        "alpha_levels": cfg.k,
        "choice": cfg.rule.name,
        "choice_params": [float(c) for c in cfg.cparams],
        "method": cfg.values["method"],
        "dt": cfg.dt,
        "tick_period": cfg.period,
        "substeps_per_tick": cfg.substeps,
        "publish_every": int(cfg.values["publish_every"]),
        "model_parameters": cfg.params.as_values(),
        "fuzzy_parameters": cfg.params.fuzzy_values(),
        "solution": cfg.values.get("solution", "gh"),
        "initial_state": cfg.x0.tolist(),
        "parameters": vals,
    }


def custom_data(cfg: Config) -> dict[str, str]:
    """``custom_data`` entries for a bag recorded with ``cfg`` from the start."""
    desc = config_json(cfg, "start", 0)
    return {
        "fuzzy_hdc.model": cfg.model.name,
        "fuzzy_hdc.alpha_levels": str(cfg.k),
        "fuzzy_hdc.choice": cfg.rule.name,
        "fuzzy_hdc.dt": repr(cfg.dt),
        "fuzzy_hdc.tick_period": repr(cfg.period),
        "fuzzy_hdc.substeps_per_tick": str(cfg.substeps),
        "fuzzy_hdc.publish_every": str(desc["publish_every"]),
        "fuzzy_hdc.initial_state": json.dumps(desc["initial_state"]),
        "fuzzy_hdc.parameters": json.dumps(desc["parameters"]),
        "fuzzy_hdc.solution": str(desc["solution"]),
        "fuzzy_hdc.fuzzy_parameters": json.dumps(desc["fuzzy_parameters"]),
        "fuzzy_hdc.config": json.dumps(desc),
    }


def final_data(stepper: Any) -> dict[str, str]:
    """``custom_data`` entries known at the end of a run: for the attainable set
    (``solution: extension``), ``fuzzy_hdc.error_estimate``, JSON with the model time and per
    state the error estimate now, its largest so far and that relative to the largest
    support width (docs/UNCERTAINTY.md, The error estimate); empty for the gH solution."""
    estimate = getattr(stepper, "error_estimate", None)
    if estimate is None:
        return {}
    states = {
        s: {**e, "error_share": None if np.isnan(e["error_share"]) else e["error_share"]}
        for s, e in estimate().items()
    }
    doc = {"t": float(stepper.t), "samples": int(stepper.design.size), "states": states}
    return {"fuzzy_hdc.error_estimate": json.dumps(doc)}


#: the OS name of the thread that hands the queue to the writer process (``top -H``)
RECORDER_THREAD = "hdc_recorder"
#: that thread drains the queue every DRAIN_S, in frames of at most SLICE queued groups (a
#: tick is one group)
DRAIN_S, SLICE = 0.25, 300
#: how long the writer process may take to open the bag, and to close it (s)
START_S, CLOSE_S = 30.0, 30.0
#: the pipe to the writer process is widened to this many bytes where the OS allows it
PIPE_BYTES = 1 << 20
_F_SETPIPE_SZ = 1031  # Linux fcntl


class Recorder:
    """A BagWriter in a process of its own (:mod:`.recorder_process`), fed from a queue, and
    that never raises: an unwritable path or a full disk is reported once (``error``) and
    later messages are counted in ``dropped``. ``overwrite=False`` refuses an existing file
    (``error`` names it).

    :meth:`write` and :meth:`write_group` (a tick's messages in one call) only append to a
    deque (safe from any thread). A thread drains it every ``interval`` s into the pipe to the
    writer process, which frames the messages, closes chunks and writes the file: that work
    never holds this process's interpreter lock, so it never holds up a tick. Order is kept
    (one deque, one pipe). Beyond ``max_queued`` waiting groups (a disk that cannot keep up)
    new messages are dropped and counted. :meth:`close` hands over what is queued and waits
    for the writer to finalize the bag. Should this process die (even by SIGKILL), the writer
    process still finalizes the bag with what it got: all but the last drain's worth.

    The counters come from the writer process's status (a few times a second): ``written``
    is what is in closed chunks in the file; ``written + dropped`` is every message offered
    once closed.
    """

    def __init__(
        self,
        path: str,
        compression: str,
        data: dict[str, str],
        interval: float = DRAIN_S,
        max_queued: int = 50_000,
        overwrite: bool = False,
    ) -> None:
        self.path = path
        self.error: str | None = None
        self.reported = False
        self._dropped = 0  # messages never handed over (queue full, no writer)
        self._sent = 0  # messages handed over
        self._status: dict[str, Any] = {}
        self._ended = threading.Event()  # the writer process's stdout ended
        self._first = threading.Event()
        self._queue: deque[tuple[Sequence[str], Sequence[bytes], int]] = deque()
        self._max_queued = max_queued
        self._interval = interval
        self._ids: dict[str, int] = {}
        self._group_ids: dict[tuple[str, ...], bytes] = {}
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._proc = _start_writer_process(path)
        if isinstance(self._proc, str):
            self.error, self._proc = f"cannot record to {path}: {self._proc}", None
            return
        self._reader = threading.Thread(
            target=self._read_status, name="hdc_recorder_status", daemon=True
        )
        self._reader.start()
        _widen(self._proc.stdin)
        opened = pickle.dumps((path, compression, dict(data), bool(overwrite)))
        if not self._send(process.OPEN, opened) or not self._first.wait(START_S):
            self.error = f"cannot record to {path}: the writer process did not start"
        elif not self._status:
            self.error = f"cannot record to {path}: the writer process ended at its start"
        elif not self._status.get("ok"):
            self.error = self._status.get("error") or f"cannot record to {path}"
        if self.error is not None:
            self._end_process()
            return
        self._thread = threading.Thread(target=self._run, name="hdc_recorder", daemon=True)
        self._thread.start()

    @property
    def ok(self) -> bool:
        return self._thread is not None and bool(self._status.get("ok")) and not self._gone

    @property
    def _gone(self) -> bool:
        """The writer process ended without its final status (it died)."""
        return self._ended.is_set() and not self._status.get("final")

    @property
    def dropped(self) -> int:
        """Messages that did not and will not reach the file (after the writer process died:
        every message handed over that its last status did not count as in the file)."""
        st = self._status
        if self._gone:
            return self._dropped + self._sent - st.get("flushed", 0)
        return self._dropped + st.get("dropped", 0) + st.get("lost", 0)

    @property
    def written(self) -> int:
        """Messages in the file (in closed chunks: what a reader finds, also after an error),
        as the writer process last reported."""
        return int(self._status.get("flushed", 0))

    @property
    def queued(self) -> int:
        """Groups waiting to be handed to the writer process."""
        return len(self._queue)

    def failure(self) -> str | None:
        """The error text once writing has failed (None while fine)."""
        if self.error is None:
            self.error = self._status.get("error")
        if self.error is None and self._gone:
            self.error = f"recording to {self.path} failed: the writer process ended"
        return self.error

    def add_topic(self, name: str, type_name: str, qos: Any = None, latched: bool = False) -> None:
        """Register a topic (``qos``: rclpy profiles or :class:`~..bag.qos.QosProfile`)."""
        if self._thread is None:
            return
        self._ids.setdefault(name, len(self._ids))
        self._send(process.TOPIC, pickle.dumps((name, type_name, _profiles(qos), latched)))

    def write(self, topic: str, data: bytes, t_ns: int) -> None:
        """Queue one serialized message (log time = publish time = ``t_ns``)."""
        self.write_group((topic,), (data,), t_ns)

    def write_group(self, topics: Sequence[str], data: Sequence[bytes], t_ns: int) -> None:
        """Queue serialized messages that share one time (``topics[i]`` for ``data[i]``)."""
        if not self.ok or len(self._queue) >= self._max_queued:
            self._dropped += len(data)
            return
        self._queue.append((topics, data, t_ns))

    # ------------------------------------------------------------------ the drain thread
    def _run(self) -> None:
        name_os_thread(RECORDER_THREAD)
        while not self._stop.wait(self._interval):
            self._drain()
        self._drain()
        self._end_process()

    def _drain(self) -> None:
        """Hand what is queued to the writer process, SLICE groups per frame."""
        q = self._queue
        while q:
            groups, numbers = [], []
            for _ in range(min(SLICE, len(q))):
                group = q.popleft()
                try:
                    numbers.append(self._topic_numbers(group[0]))
                except KeyError as exc:  # a topic never added: that group is dropped
                    self._dropped += len(group[1])
                    self.error = self.error or f"recording failed: unknown topic {exc.args[0]}"
                    continue
                groups.append(group)
            if not groups:
                continue
            data = list(chain.from_iterable(g[1] for g in groups))
            ids = b"".join(numbers)
            sizes = np.fromiter((len(g[1]) for g in groups), np.int64, len(groups))
            times = np.repeat(np.fromiter((g[2] for g in groups), np.int64, len(groups)), sizes)
            if self._send(process.BATCH, process.batch_payload(ids, times, data)):
                self._sent += len(data)
            else:
                self._dropped += len(data)

    def _topic_numbers(self, topics: Sequence[str]) -> bytes:
        key = tuple(topics)
        got = self._group_ids.get(key)
        if got is None:
            got = np.array([self._ids[t] for t in key], "<u2").tobytes()
            if len(self._group_ids) > 4096:  # only a caller of many topic mixes gets here
                self._group_ids.clear()
            self._group_ids[key] = got
        return got

    def _send(self, kind: bytes, payload: bytes) -> bool:
        """Write one frame to the writer process; False when it is gone."""
        proc = self._proc
        if proc is None or self._gone:
            return False
        with self._send_lock:
            try:
                fd = proc.stdin.fileno()
                _write_all(fd, process.HEAD.pack(kind, len(payload)))
                _write_all(fd, payload)
                return True
            except (OSError, ValueError):  # the process ended, or its pipe was closed
                return False

    def _read_status(self) -> None:
        for line in iter(lambda: self._proc.stdout.readline(1 << 16), b""):
            with contextlib.suppress(ValueError):
                self._status = json.loads(line)
                self._first.set()
        self._ended.set()
        self._first.set()

    def _end_process(self) -> None:
        """Close the pipe (the writer finalizes the bag) and wait for the process (killed
        after CLOSE_S), then for its last status."""
        proc = self._proc
        with self._send_lock, contextlib.suppress(OSError):
            proc.stdin.close()
        try:
            proc.wait(CLOSE_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(CLOSE_S)
        self._ended.wait(CLOSE_S)

    def close(self, final_data: dict[str, str] | None = None) -> None:
        """Hand over what is queued, let the writer process finalize the bag, wait for it;
        ``final_data``: ``custom_data`` entries known only now (:func:`final_data`)."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        if final_data:
            self._send(process.CUSTOM, pickle.dumps(dict(final_data)))
        self._stop.set()
        thread.join(2 * CLOSE_S + 5.0)
        if thread.is_alive():  # stuck writing to a writer that stopped reading
            self._proc.kill()
            thread.join(CLOSE_S)


def _start_writer_process(path: str) -> subprocess.Popen | str:
    """The writer process, running the same package as this one (``path`` is its argument
    only for ``ps`` to show); a reason when it cannot start. A package outside the site
    directories (a source tree) is put on the process's PYTHONPATH."""
    env = dict(os.environ)
    root = Path(process.__file__).resolve().parents[2]
    sites = {Path(p).resolve() for p in (*site.getsitepackages(), site.getusersitepackages())}
    if root not in sites:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(root), env.get("PYTHONPATH")) if p)
    try:
        return subprocess.Popen(
            [sys.executable, "-m", process.__name__, path],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
    except OSError as exc:
        return f"cannot start the writer process ({exc})"


def _profiles(qos: Any) -> Any:
    """``qos`` as picklable :class:`QosProfile` values (rclpy profiles converted)."""
    from fuzzy_hdc_ros.bag.qos import QosProfile

    if qos is None or isinstance(qos, QosProfile):
        return qos
    if isinstance(qos, list | tuple):
        return [_profiles(q) for q in qos]
    return QosProfile.from_rclpy(qos)


def _widen(pipe: Any) -> None:
    with contextlib.suppress(OSError, AttributeError):
        fcntl.fcntl(pipe.fileno(), _F_SETPIPE_SZ, PIPE_BYTES)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
