"""Local refinement of a running attainable set: new samples around the extreme ones, caught
up from the start in the background and adopted on a fixed schedule.

A sample's trajectory starts at t0, so a new sample must be run over everything the running
ones went through. The stepper keeps the inputs of every call (:class:`History`); a round

1. starts at the first call at or after its start step: the seeds are the samples that held
   a bound most often since the last round, the candidates the points ``step`` away from
   them along every uncertain dimension of their box (:func:`.sampling.neighbours`, at most
   ``batch``; the step cycles 1/2, 1/4, 1/8, 1/16 of the box);
2. runs the candidates from t0 over the recorded inputs on the refinement's own thread (one
   per stepper, started with it: starting a thread on the calling thread takes up to a
   millisecond and more; the compiled step releases the GIL), following the history as it
   grows, many calls' inputs in one compiled call (per call, the Python around it would
   hold the GIL as long as the step);
3. is adopted at the first call at or after ``start + max(min_delay, start / 5)`` steps: the
   calling thread waits until the candidates have caught up, keeps those that reach beyond
   the running envelope now, and the stepper goes on with them (tier 1 until the next round:
   the error estimate is how far the last round reaches).

Start and adoption depend on model steps only, so a run and its re-simulation (the same
inputs in the same calls) adopt the same samples at the same step. Rounds stop when
``budget`` samples were added or the history reaches :data:`MAX_HISTORY_STEPS`.
"""

from __future__ import annotations

import contextlib
import os
import threading
import weakref
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble

#: the longest history a round replays (steps); later the refinement stops
MAX_HISTORY_STEPS = 10_000_000
#: steps per compiled call of a round's catch-up: one call of the candidates (about 64)
#: over this many steps takes about a millisecond; each call costs the GIL once
REPLAY_STEPS = 1000
#: the unit-box steps of successive rounds
STEPS = (0.5, 0.25, 0.125, 0.0625)
#: seconds between the idle worker's checks that it is still wanted (a bound on each wait)
IDLE_WAIT = 1.0


@dataclass
class History:
    """The held inputs of every call since t0: ``steps[c]`` steps with ``values[c]``."""

    n_in: int
    steps: list[int] = field(default_factory=list)
    values: list[tuple[float, ...]] = field(default_factory=list)
    total: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def append(self, n_steps: int, values: Sequence[float]) -> None:
        with self.lock:
            self.steps.append(int(n_steps))
            self.values.append(tuple(float(v) for v in values))
            self.total += int(n_steps)

    def entries(self, start: int) -> list[tuple[int, tuple[float, ...]]]:
        """The calls from index ``start`` on (a copy: the history may grow meanwhile)."""
        with self.lock:
            return list(zip(self.steps[start:], self.values[start:], strict=True))


class Worker:
    """The thread that runs the rounds of one stepper, one after the other, until closed."""

    def __init__(self) -> None:
        self._jobs: deque[Round] = deque()
        self._current: Round | None = None
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name="hdc_refine", daemon=True)
        self._thread.start()

    def submit(self, rnd: Round) -> None:
        """Queue a round; RuntimeError once closed (its thread no longer runs rounds, so a
        round queued then would never be done)."""
        with self._cv:
            if self._closed:
                raise RuntimeError("the refinement worker is closed")
            self._jobs.append(rnd)
            self._cv.notify()

    def _loop(self) -> None:
        _background()
        while True:
            with self._cv:
                while not self._jobs and not self._closed:
                    self._cv.wait(IDLE_WAIT)
                if not self._jobs:
                    return
                rnd = self._current = self._jobs.popleft()
            try:
                rnd.run()
            except Exception as exc:  # the round ends; its finish() reports it
                rnd.error = exc
            finally:
                with self._cv:
                    self._current = None
                rnd.idle.set()

    def close(self, timeout: float = 10.0) -> None:
        """Stop the rounds it has (their ensembles stay with them) and end the thread,
        waiting for it at most ``timeout`` seconds (the compiled call in progress)."""
        with self._cv:
            self._closed = True
            rounds = [*self._jobs, *([self._current] if self._current else [])]
            self._cv.notify()
        for rnd in rounds:
            rnd.stop()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)


class Round:
    """One round, run by the stepper's :class:`Worker`: ``build()`` gives the candidates (a
    design and its ensemble, from a snapshot the caller took), then they are caught up with
    the history."""

    def __init__(
        self,
        build: Callable[[], tuple[sampling.Design, Ensemble] | None],
        history: History,
        adopt_at: int,
        worker: Worker,
    ) -> None:
        self.build, self.history, self.adopt_at = build, history, adopt_at
        self.design: sampling.Design | None = None
        self.ens: Ensemble | None = None
        self.done = 0  # history entries replayed
        self.error: Exception | None = None  # what ended the round on the worker, if any
        self.idle = threading.Event()  # set when the worker is done with this round
        self._stop = False
        self._more = threading.Condition()
        worker.submit(self)

    def run(self) -> None:
        """The worker's part: build, then follow the history until told to stop."""
        built = self.build()
        if built is None:
            return
        self.design, self.ens = built
        while not self._stop:
            todo = self.history.entries(self.done)
            if not todo:
                with self._more:
                    self._more.wait(0.05)
                continue
            for batch in _batches(todo):
                if self._stop:
                    return
                self._replay(batch)

    def _replay(self, entries: list[tuple[int, tuple[float, ...]]]) -> None:
        """Run the candidates over consecutive history entries in one compiled call."""
        assert self.ens is not None
        steps = np.array([n for n, _ in entries], dtype=np.int64)
        held = np.repeat(np.array([v for _, v in entries], dtype=float), steps, axis=0)
        self.ens.run(self.ens.inputs(len(held), 0.0, held=held), len(held))
        self.done += len(entries)

    def wake(self) -> None:
        with self._more:
            self._more.notify()

    def stop(self) -> None:
        """Tell the worker to end its part of this round (it returns at the next batch)."""
        self._stop = True
        self.wake()

    def _halt(self) -> None:
        """Stop the worker's part and wait until the worker is done with it."""
        self.stop()
        self.idle.wait()

    def finish(self) -> bool:
        """Catch up with every call recorded so far (in this thread if need be); False when
        the round had no candidates or failed on the worker (``error``)."""
        self._halt()
        if self.ens is None or self.error is not None:
            return False
        for batch in _batches(self.history.entries(self.done)):
            self._replay(batch)
        return True

    def cancel(self) -> None:
        self._halt()
        if self.ens is not None:
            self.ens.close()


def _batches(
    entries: list[tuple[int, tuple[float, ...]]],
) -> list[list[tuple[int, tuple[float, ...]]]]:
    """Consecutive entries in runs of about :data:`REPLAY_STEPS` steps (a longer call would
    make an adoption wait longer for the one in progress)."""
    out: list[list[tuple[int, tuple[float, ...]]]] = [[]]
    steps = 0
    for e in entries:
        if steps >= REPLAY_STEPS:
            out.append([])
            steps = 0
        out[-1].append(e)
        steps += e[0]
    return out if out[0] else []


def _background() -> None:
    """This thread at normal scheduling, niced: it inherits the tick thread's real-time
    policy otherwise, and the catch-up must never delay a tick."""
    with contextlib.suppress(AttributeError, OSError, PermissionError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))  # this thread (Linux)
    with contextlib.suppress(AttributeError, OSError):
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)


@dataclass
class LiveRefinement:
    """The refinement schedule of one stepper (module docstring)."""

    budget: int
    batch: int = 64
    first: int = 1000  # steps before the first round
    min_delay: int = 2000  # steps from a round's start to its adoption, at least
    delay_share: float = 0.2  # and at least this share of the steps so far
    added: int = 0
    rounds: int = 0
    next_start: int = 0
    active: Round | None = None
    stopped: str = ""
    worker: Worker | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.next_start = self.first
        self.worker = Worker()
        # a stepper dropped without close(): its idle worker ends with it
        weakref.finalize(self, self.worker.close)

    @property
    def running(self) -> bool:
        return not self.stopped and self.added < self.budget

    def stop(self, why: str) -> None:
        if self.active is not None:
            self.active.cancel()
            self.active = None
        if self.worker is not None:
            self.worker.close()
            self.worker = None
        self.stopped = self.stopped or why
