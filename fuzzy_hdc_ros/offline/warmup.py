"""Compile (or load from numba's cache) every kernel the node and the CLI use, and say so.

A fresh install has no JIT cache: the first ``hdc_node`` or ``fuzzy-hdc`` run compiles the
numba kernels for several seconds before anything happens. :func:`load` runs each compiled
path once on tiny inputs, so that numba caches it (``cache=True``: a ``__pycache__`` next to
the sources, or ``NUMBA_CACHE_DIR``); ``fuzzy-hdc warmup`` and the package build
(``setup.py``'s ``build_py``, which colcon and ``pip install .`` run) call it, so a start after
them loads everything from the cache. :func:`prepare` is what the entry points call first:
it sets ``AMENT_PREFIX_PATH`` when unset and, when there is no cache yet, logs that it is
compiling and how long that took. With a valid cache it only imports the solver (the
compiled functions load as their modules import; a model's load when it is first used), so
a start pays for the model it runs and nothing else.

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

#: seconds of silence before the public fallback (cache state unknown) says it is compiling
NOTICE_AFTER = 1.0


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def load(bag: bool = True, bytecode: bool = False) -> list[str]:
    """Run every compiled path once (both models, each with both solutions, the held inputs
    of a node tick and the signals of the CLI, a profile evaluated in Python, a first bag
    written when ``bag``), and with ``bytecode`` the package byte-compiled (see
    :func:`compile_bytecode`); returns what was done. One kernel signature serves every
    method, choice rule and fallback (they are run-time codes), so one run per model and
    solution compiles all of them."""
    import numpy as np

    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.solver import signals
    from fuzzy_hdc_ros.solver.factory import SOLUTIONS, make_stepper

    done = []
    for name in registry.names():
        for solution in SOLUTIONS:
            extension = {"samples": 2, "threads": 1} if solution == "extension" else {}
            stepper = make_stepper(name, 3, solution=solution, **extension)
            n_in = len(stepper.model.inputs)
            stepper.advance_held(2, np.zeros(n_in))  # the node's tick (compiled entry point)
            stepper.advance(2, [signals.parse("sine:1,1")] * n_in)  # the CLI's signals
        done.append(f"model {name}")
    signals.parse("sine:1,1")(0.0)  # fuzzy-hdc command evaluates profiles in Python
    done.append("input profiles")
    if bag:
        _bag()
        done.append("bag writer")
    if bytecode and compile_bytecode():
        done.append("bytecode")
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


@contextlib.contextmanager
def compile_notice(
    prog: str, log: Callable[[str], None] = _stderr
) -> Iterator[tuple[bool, str] | None]:
    """Log before and after the block when it compiles kernels (no usable JIT cache); the
    block gets the cache state.

    Whether the cache is there comes from
    :func:`fuzzy_hdc_ros.solver.numba_internals.kernel_cached` (``(cached, cache_dir)``, or
    None when it cannot tell); then a line is logged after :data:`NOTICE_AFTER` s of
    silence instead.
    """
    from fuzzy_hdc_ros.solver.numba_internals import kernel_cached

    state = kernel_cached()
    t0 = time.monotonic()
    timer = None
    said = threading.Event()
    first = f"{prog}: compiling the numba kernels (no JIT cache yet; once per install, "
    first += "`fuzzy-hdc warmup` does it ahead) ..."
    if state is not None and not state[0]:
        log(first)
        said.set()
    elif state is None:

        def late() -> None:
            said.set()
            log(f"{prog}: loading the numba kernels (compiling them if not cached) ...")

        timer = threading.Timer(NOTICE_AFTER, late)
        timer.daemon = True
        timer.start()
    try:
        yield state
    finally:
        if timer is not None:
            timer.cancel()
    if said.is_set():
        where = f"; cached in {state[1]}" if state is not None else ""
        log(f"{prog}: numba kernels ready after {time.monotonic() - t0:.1f} s{where}")


@contextlib.contextmanager
def _exit_on_signals(code: int, prog: str, log: Callable[[str], None]) -> Iterator[None]:
    """SIGINT or SIGTERM in the block ends the process with ``code`` at once (main thread
    only). A KeyboardInterrupt cannot be relied on here: numba swallows it in parts of a
    compile (the start then goes on). Nothing is open yet that needs closing, and numba
    writes its cache files atomically (a temporary file, then a rename)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        log(f"{prog}: stopped while loading the numba kernels")
        os._exit(code)

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def prepare(
    prog: str,
    log: Callable[[str], None] = _stderr,
    bag: bool = True,
    interrupt_code: int | None = None,
) -> None:
    """First call of an entry point: ``AMENT_PREFIX_PATH`` (see
    :func:`fuzzy_hdc_ros.resources.default_ament_prefix`), then under
    :func:`compile_notice` the solver imported (the kernel cache is valid: see
    :func:`import_solver`) or every kernel compiled (:func:`load`). With ``interrupt_code``,
    SIGINT or SIGTERM meanwhile end the process with that code (the node's 0, the CLI's
    130)."""
    from fuzzy_hdc_ros.resources import default_ament_prefix

    default_ament_prefix()
    guard = (
        _exit_on_signals(interrupt_code, prog, log)
        if interrupt_code is not None
        else contextlib.nullcontext()
    )
    with guard:
        from fuzzy_hdc_ros.solver.numba_internals import load_target

        load_target()  # numba without scipy.linalg (see there)
        with compile_notice(prog, log) as state:
            if state is not None and state[0]:
                import_solver()
            else:
                with _collecting():
                    load(bag=bag)


@contextlib.contextmanager
def _collecting() -> Iterator[None]:
    """Garbage collections on inside (compiling leaves much cyclic garbage), as they were
    after (``hdc_node`` starts without them)."""
    was = gc.isenabled()
    gc.enable()
    try:
        yield
    finally:
        if not was:
            gc.disable()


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
    done = load(bag=bag, bytecode=True)
    print(f"fuzzy_hdc_ros warmup: {', '.join(done)} in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
