"""Compile (or load from numba's cache) every kernel the node and the CLI use, and say so
whenever a start compiles.

A fresh install has no JIT cache: the first ``hdc_node`` or ``fuzzy-hdc`` run compiles the
numba kernels it needs for several seconds before anything happens. :func:`load` runs each
compiled path once on tiny inputs, so that numba caches it (``cache=True``: a ``__pycache__``
next to the sources, or ``NUMBA_CACHE_DIR``); ``fuzzy-hdc warmup`` (with a progress bar) and
the package build (``setup.py``'s ``build_py``, which colcon and ``pip install .`` run) call
it, so a start after them loads everything from the cache.

:func:`prepare` is what the entry points wrap their start in: it sets ``AMENT_PREFIX_PATH``
when unset, imports the solver, and, under :func:`compile_notice`, lets the start compile
lazily only what its model and solution use (the models compile when first used,
:func:`fuzzy_hdc_ros.models.registry.get`; the attainable set's kernels when an ensemble first
runs). :func:`compile_notice` listens to numba's ``numba:compile`` event (broadcast for every
function numba compiles, never for one it loads from its cache): the notice is printed when
the first compile starts, whatever the cache holds (none, a stale one, or the half of one a
stopped compile left), and how long compiling took when the block ends.

``python -m fuzzy_hdc_ros.offline.warmup`` is :func:`load` for the build (no ROS needed;
the bag part is skipped when mcap or PyYAML are not importable); it and ``fuzzy-hdc
warmup`` also byte-compile the package (:func:`compile_bytecode`).
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def steps(bag: bool = True, bytecode: bool = False) -> list[tuple[str, Callable[[], Any]]]:
    """What :func:`load` does, as ``(name, action)`` in order: both models, each with both
    solutions (the held inputs of a node tick and the signals of the CLI), a profile
    evaluated in Python, a first bag written when ``bag``, and with ``bytecode`` the package
    byte-compiled (see :func:`compile_bytecode`). One kernel signature serves every method,
    choice rule and fallback (they are run-time codes), so one run per model and solution
    compiles all of them."""
    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.solver.factory import SOLUTIONS

    out: list[tuple[str, Callable[[], Any]]] = [
        (f"model {name}, {solution}", lambda n=name, s=solution: run_model(n, s))
        for name in registry.names()
        for solution in SOLUTIONS
    ]
    out.append(("input profiles", _profiles))
    if bag:
        out.append(("bag writer", _bag))
    if bytecode:
        out.append(("bytecode", compile_bytecode))
    return out


def run_model(name: str, solution: str) -> None:
    """Compile (or load from the cache) what a device of model ``name`` with ``solution``
    runs: a node's tick and the CLI's signals."""
    import numpy as np

    from fuzzy_hdc_ros.solver import signals
    from fuzzy_hdc_ros.solver.factory import make_stepper

    # two sample ranges, as on any multi-core machine: their envelopes merge (compiled too)
    extension = {"samples": 2, "threads": 2} if solution == "extension" else {}
    stepper = make_stepper(name, 3, solution=solution, **extension)
    n_in = len(stepper.model.inputs)
    stepper.advance_held(2, np.zeros(n_in))  # the node's tick (compiled entry point)
    stepper.advance(2, [signals.parse("sine:1,1")] * n_in)  # the CLI's signals


def _profiles() -> None:
    from fuzzy_hdc_ros.solver import signals

    signals.parse("sine:1,1")(0.0)  # fuzzy-hdc command evaluates profiles in Python


def load(bag: bool = True, bytecode: bool = False, progress: bool = False) -> list[str]:
    """Run :func:`steps`; returns the names of those done (``bytecode`` only when it could be
    written). ``progress``: a tqdm bar on stderr naming the step running."""
    todo = steps(bag=bag, bytecode=bytecode)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="warmup", unit="step", file=sys.stderr, leave=True)
    done = []
    try:
        for name, action in todo:
            if bar is not None:
                bar.set_description(name)
            if action() is not False:
                done.append(name)
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.set_description("warmup")
            bar.close()
    return done


def compile_bytecode() -> bool:
    """Byte-compile the package into its ``__pycache__`` (only the files whose ``.pyc`` is
    missing or out of date); False when that is not writable. Python reads these even with
    ``PYTHONDONTWRITEBYTECODE=1`` (which only stops it writing them, and stops setuptools'
    ``install_lib`` from compiling): without them every start compiles each module it
    imports from source. ``pip install`` compiles them itself."""
    import compileall

    package = Path(__file__).resolve().parents[1]
    return bool(compileall.compile_dir(package, quiet=2))


def _bag() -> None:
    """A two-message bag through the recorder's path (``BagWriter.write_batch``)."""
    from fuzzy_hdc_ros.bag.writer import BagWriter

    float64 = ("ros2msg", "float64 data\n")
    with (
        tempfile.TemporaryDirectory(prefix="fuzzy_hdc_warmup_") as tmp,
        BagWriter(Path(tmp) / "w.mcap", compression="none") as w,
    ):
        w.add_topic("/u", "std_msgs/msg/Float64", definition=float64, type_hash="")
        w.write_batch(["/u", "/u"], [b"\x00\x01\x00\x00" + bytes(12)] * 2, [1, 2])


NOTICE = "compiling the numba kernels (not in the JIT cache yet; once per install, "
NOTICE += "`fuzzy-hdc warmup` does it ahead) ..."


@contextlib.contextmanager
def stderr_writer() -> Iterator[Callable[[str], None]]:
    """A line writer to stderr as it is when the block starts: a copy of its file
    descriptor, so that a block that holds fd 2 (as ``hdc_node`` does while the node is
    built) does not hold these lines; ``print`` to stderr where it has no file (captured)."""
    try:
        fd = os.dup(sys.stderr.fileno())
    except (AttributeError, OSError, ValueError):  # a stderr without a file (captured)
        yield _stderr
        return

    def write(text: str) -> None:
        sys.stderr.flush()
        os.write(fd, (text + "\n").encode(errors="replace"))

    try:
        yield write
    finally:
        os.close(fd)


class _Compiles:
    """numba's ``numba:compile`` listener of :func:`compile_notice`: the first compile starts
    -> ``first()``; each outermost compile's start and end -> ``compiling(True/False)``;
    the seconds spent in outermost compiles. numba compiles under one lock, so a depth
    counter is enough."""

    def __init__(self, first: Callable[[], None], compiling: Callable[[bool], None]) -> None:
        from numba.core import event

        outer = self

        class Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                outer._start()

            def on_end(self, ev: Any) -> None:
                outer._end()

        self.listener = Listener()
        self._first, self._compiling = first, compiling
        self.depth, self.count, self.seconds = 0, 0, 0.0
        self._t0 = 0.0

    def _start(self) -> None:
        if self.depth == 0:
            self._compiling(True)
            if self.count == 0:
                self._first()
            self.count += 1
            self._t0 = time.monotonic()
        self.depth += 1

    def _end(self) -> None:
        self.depth = max(0, self.depth - 1)
        if self.depth == 0:
            self.seconds += time.monotonic() - self._t0
            self._compiling(False)


@contextlib.contextmanager
def compile_notice(
    prog: str,
    log: Callable[[str], None] | None = None,
    interrupt_code: int | None = None,
) -> Iterator[None]:
    """Log :data:`NOTICE` when numba starts compiling the first function in the block (not
    when everything loads from the cache), and at its end how long compiling took and where
    the cache is. ``log``: a line writer (default: stderr as it is when the block starts).
    With ``interrupt_code``, SIGINT or SIGTERM while numba compiles end the process with that
    code at once, one between two compiles at the next compile (main thread only; numba
    swallows a KeyboardInterrupt in parts of a compile, and the start would go on; nothing
    is open yet that needs closing, and numba writes its cache files atomically: a
    temporary file, then a rename)."""
    writer = stderr_writer() if log is None else contextlib.nullcontext(log)
    with writer as write, _compile_notice(prog, write, interrupt_code):
        yield


@contextlib.contextmanager
def _compile_notice(
    prog: str, log: Callable[[str], None], interrupt_code: int | None
) -> Iterator[None]:
    from numba.core import event

    guard = _SignalExit(interrupt_code, prog, log)
    collecting = _Collecting()

    def compiling(on: bool) -> None:
        guard.arm(on)
        collecting.arm(on)

    compiles = _Compiles(lambda: log(f"{prog}: {NOTICE}"), compiling)
    event.register("numba:compile", compiles.listener)
    try:
        yield
        if compiles.count:
            from fuzzy_hdc_ros.solver.numba_internals import kernel_cached

            state = kernel_cached()
            where = f"; cached in {state[1]}" if state is not None else ""
            log(f"{prog}: numba kernels compiled in {compiles.seconds:.1f} s{where}")
    finally:
        event.unregister("numba:compile", compiles.listener)
        compiling(False)
        guard.release()


class _SignalExit:
    """While armed (main thread only): SIGINT or SIGTERM end the process with ``code``. In
    the gaps between two compiles the handlers that were there before run, and the signal is
    noted: the next compile that starts ends the process instead (a stop that falls in a gap
    would otherwise wait for every later compile). :meth:`release` restores them for good."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, code: int | None, prog: str, log: Callable[[str], None]) -> None:
        self.code, self.prog, self.log = code, prog, log
        self._old: dict[int, Any] | None = None
        self._noted = False

    def _stop(self, signum: int, frame: object) -> None:
        self.log(f"{self.prog}: stopped while compiling the numba kernels")
        os._exit(self.code if self.code is not None else 1)

    def _between(self, signum: int, frame: object) -> None:
        old = self._old.get(signum) if self._old is not None else None
        if old == signal.SIG_IGN:  # ignored before: ignored now
            return
        self._noted = True
        if callable(old):
            old(signum, frame)
        else:  # SIG_DFL: the process would end now
            self._stop(signum, frame)

    def _usable(self) -> bool:
        return self.code is not None and threading.current_thread() is threading.main_thread()

    def arm(self, on: bool) -> None:
        if not self._usable():
            return
        if on and self._noted:
            self._stop(0, None)
        if self._old is None:
            if not on:
                return
            self._old = {s: signal.getsignal(s) for s in self.SIGNALS}
        for s in self.SIGNALS:
            signal.signal(s, self._stop if on else self._between)

    def release(self) -> None:
        """The handlers as they were before the first compile."""
        if self._old is not None and self._usable():
            for s, handler in self._old.items():
                if handler is not None:  # None: not installed from Python
                    signal.signal(s, handler)
            self._old = None


#: collection thresholds while numba compiles: it makes millions of short-lived IR objects
#: (its inliner deep-copies every inlined function's IR), and with the default thresholds
#: collections of the older generations walk that growing heap again and again; with these
#: the young generation is collected often and the older ones seldom: a shorter compile, for
#: a higher peak of memory (docs/NODE.md, First start)
COMPILE_THRESHOLDS = (100_000, 50, 1000)


class _Collecting:
    """While armed: garbage collections on (compiling leaves much cyclic garbage; ``hdc_node``
    starts without them) at :data:`COMPILE_THRESHOLDS`; after, as they were."""

    def __init__(self) -> None:
        self._was: tuple[bool, tuple[int, int, int]] | None = None

    def arm(self, on: bool) -> None:
        if on and self._was is None:
            self._was = (gc.isenabled(), gc.get_threshold())
            gc.set_threshold(*COMPILE_THRESHOLDS)
            gc.enable()
        elif not on and self._was is not None:
            enabled, thresholds = self._was
            gc.set_threshold(*thresholds)
            if not enabled:
                gc.disable()
            self._was = None


@contextlib.contextmanager
def prepare(
    prog: str,
    log: Callable[[str], None] | None = None,
    interrupt_code: int | None = None,
) -> Iterator[None]:
    """Wrap an entry point's start: ``AMENT_PREFIX_PATH`` (see
    :func:`fuzzy_hdc_ros.resources.default_ament_prefix`), numba's array implementations
    (:func:`~fuzzy_hdc_ros.solver.numba_internals.load_target`) unless the cache holds the
    kernels (a start that loads from the cache does not import them:
    :func:`~fuzzy_hdc_ros.solver.numba_internals.lean_cache_loads`), then, under
    :func:`compile_notice` (with ``interrupt_code``: the node's 0, the CLI's 130), the solver
    imported (:func:`import_solver`) and the block, which compiles what it uses (garbage
    collections on while numba compiles, see :class:`_Collecting`)."""
    from fuzzy_hdc_ros.resources import default_ament_prefix

    default_ament_prefix()
    from fuzzy_hdc_ros.solver.numba_internals import kernel_cached, load_target

    with compile_notice(prog, log, interrupt_code):
        cached = kernel_cached()  # imports no model: compiles nothing
        if cached is None or not cached[0]:  # a compile ahead: numba without scipy.linalg
            load_target()
        import_solver()
        yield


def import_solver() -> None:
    """Import the solver: the kernel, the choice rules, the signals and the model hooks'
    signatures load from numba's cache as they import (explicit signatures; a function
    whose entry is missing or stale compiles there). The models load when first used
    (:func:`fuzzy_hdc_ros.models.registry.get`): a start loads the one it runs."""
    import fuzzy_hdc_ros.solver.factory  # noqa: F401


def main(argv: list[str] | None = None) -> int:
    """``python -m fuzzy_hdc_ros.offline.warmup``: :func:`load` with a one-line summary."""
    t0 = time.monotonic()
    try:
        import fuzzy_hdc_ros.bag.writer  # noqa: F401 - the bag part needs mcap and PyYAML

        bag = True
    except ImportError:
        bag = False
    collecting = _Collecting()  # the build's compile, at the compile thresholds too
    collecting.arm(True)
    try:
        done = load(bag=bag, bytecode=True)
    finally:
        collecting.arm(False)
    print(f"fuzzy_hdc_ros warmup: {', '.join(done)} in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
