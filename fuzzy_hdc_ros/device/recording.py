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
"""

from __future__ import annotations

import contextlib
import json
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator, Sequence
from itertools import chain
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device.config import Config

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


#: the OS name of the writer thread (``top -H``, /proc/<pid>/task/*/comm)
RECORDER_THREAD = "hdc_recorder"
#: the writer thread drains the queue every DRAIN_S, in writes of at most SLICE queued
#: groups (a tick is one group), sleeping YIELD_S after each. Most of a write's cost is per
#: call, so fewer, larger writes cost less CPU (docs/NODE.md has the measurements). A slice
#: holds the GIL between short C calls; a waiting tick gets it within the interpreter's
#: switch interval
DRAIN_S, SLICE, YIELD_S = 0.25, 300, 5e-5
#: the interpreter's switch interval while the writer thread drains (s): a tick that wants
#: the GIL back after its kernel waits at most about this long for the writer to let go
#: (docs/NODE.md, Soak); the process's own interval is put back after each drain
DRAIN_SWITCH_S = 1e-4


class Recorder:
    """A BagWriter fed from a queue by its own thread, and that never raises: an unwritable
    path or a full disk is reported once (``error``) and later messages are counted in
    ``dropped``. ``overwrite=False`` refuses an existing file (``error`` names it).

    :meth:`write` and :meth:`write_group` (a tick's messages in one call) only append to a
    deque (safe from any thread); the writer thread drains it every ``interval`` s with
    :meth:`BagWriter.write_batch`, so MCAP framing and chunk compression (with the GIL
    released) never run inside a tick. Large batches keep the cost per message low (see
    DRAIN_S). Order is kept (one deque). Beyond ``max_queued`` waiting groups (a disk that
    cannot keep up) new messages are dropped and counted. :meth:`close` writes what is
    queued, then finalizes the bag.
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
        from fuzzy_hdc_ros.bag.writer import BagWriter

        self.path = path
        self.error: str | None = None
        self.reported = False
        self._dropped = 0
        self._writer: Any = None
        self._queue: deque[tuple[Sequence[str], Sequence[bytes], int]] = deque()
        self._max_queued = max_queued
        self._interval = interval
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        try:
            self._writer = BagWriter(
                path,
                compression=compression,
                on_error="drop",
                custom_data=data,
                overwrite=overwrite,
            )
        except Exception as exc:  # BagWriteError (also: the file exists), OSError, a bad path
            self.error = f"cannot record to {path}: {exc}"
            return
        self._thread = threading.Thread(target=self._run, name="hdc_recorder", daemon=True)
        self._thread.start()

    @property
    def ok(self) -> bool:
        return self._writer is not None and not self._writer.failed

    @property
    def dropped(self) -> int:
        """Messages that did not and will not reach the file."""
        w = self._writer
        return self._dropped + (w.dropped + w.lost if w is not None else 0)

    @property
    def written(self) -> int:
        """Messages in the file (in closed chunks: what a reader finds, also after an error)."""
        return self._writer.flushed if self._writer is not None else 0

    @property
    def queued(self) -> int:
        """Groups waiting for the writer thread."""
        return len(self._queue)

    def failure(self) -> str | None:
        """The error text once writing has failed (None while fine)."""
        if self.error is None and self._writer is not None and self._writer.failed:
            self.error = f"recording to {self.path} failed: {self._writer.error}"
        return self.error

    def add_topic(self, name: str, type_name: str, qos: Any = None, latched: bool = False) -> None:
        if self._writer is None:
            return
        try:
            self._writer.add_topic(name, type_name, qos, latched=latched)
        except Exception as exc:
            self.error = self.error or f"recording {name} failed: {exc}"

    def write(self, topic: str, data: bytes, t_ns: int) -> None:
        """Queue one serialized message (log time = publish time = ``t_ns``)."""
        self.write_group((topic,), (data,), t_ns)

    def write_group(self, topics: Sequence[str], data: Sequence[bytes], t_ns: int) -> None:
        """Queue serialized messages that share one time (``topics[i]`` for ``data[i]``)."""
        if self._writer is None or len(self._queue) >= self._max_queued:
            self._dropped += len(data)
            return
        self._queue.append((topics, data, t_ns))

    def _drain(self) -> None:
        """Write what is queued, SLICE groups at a time, with the switch interval lowered to
        DRAIN_SWITCH_S (:func:`_short_switches`); the short sleep after each slice hands the
        GIL to a tick that waits for it."""
        if not self._queue:
            return
        with _short_switches(DRAIN_SWITCH_S):
            self._write_queued()

    def _write_queued(self) -> None:
        q, w = self._queue, self._writer
        while q:
            groups = [q.popleft() for _ in range(min(SLICE, len(q)))]
            topics, data, times = zip(*groups, strict=True)
            sizes = np.fromiter(map(len, topics), np.int64, len(groups))
            data = list(chain.from_iterable(data))
            times = np.repeat(np.fromiter(times, np.int64, len(groups)), sizes)
            try:
                w.write_batch(list(chain.from_iterable(topics)), data, times)
            except Exception as exc:  # never stop the model for the bag
                self._dropped += len(data)
                self.error = self.error or f"recording failed: {exc}"
            time.sleep(YIELD_S)

    def _run(self) -> None:
        _name_os_thread(RECORDER_THREAD)
        while not self._stop.wait(self._interval):
            self._drain()

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=30.0)
            self._thread = None
        if self._writer is not None:
            self._drain()
            try:
                self._writer.close()
            except Exception as exc:
                self.error = self.error or f"closing {self.path} failed: {exc}"


_switch_lock = threading.Lock()
_switch_users = 0
_switch_saved = 0.0


@contextlib.contextmanager
def _short_switches(interval: float) -> Iterator[None]:
    """``sys.setswitchinterval`` at most ``interval`` while inside (process-wide; nested
    and concurrent users, such as the recorders of several devices, share one saved value,
    which the last one out puts back)."""
    global _switch_users, _switch_saved
    with _switch_lock:
        if _switch_users == 0:
            _switch_saved = sys.getswitchinterval()
            sys.setswitchinterval(min(_switch_saved, interval))
        _switch_users += 1
    try:
        yield
    finally:
        with _switch_lock:
            _switch_users -= 1
            if _switch_users == 0:
                sys.setswitchinterval(_switch_saved)


def _name_os_thread(name: str) -> None:
    """Give the calling thread an OS name (Linux ``prctl(PR_SET_NAME)``; Python 3.11 names
    only its own thread objects); nothing where that is not available."""
    import ctypes

    try:
        libc = ctypes.CDLL(None)  # the process's own symbols: libc's prctl on Linux
        libc.prctl(15, name.encode()[:15], 0, 0, 0)  # 15 = PR_SET_NAME
    except (OSError, AttributeError):
        pass
