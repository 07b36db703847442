"""Run a module as ``python -m`` would, and say at exit what numba compiled meanwhile.

``python test/support/jit_probe.py MODULE [ARGS ...]`` installs a listener for numba's
``numba:compile`` event (broadcast for every function numba compiles, never for one it
loads from its cache) before MODULE is imported, runs MODULE as ``__main__`` and, at exit,
writes one line to stderr: ``JIT_PROBE {"compiled": [...], "modules": [...]}``, the
functions compiled and the imported top-level packages of :data:`WATCHED`.
"""

from __future__ import annotations

import atexit
import json
import runpy
import sys

from numba.core import event

PREFIX = "JIT_PROBE "
#: packages a start of hdc_node has no use for (reported when imported); the attainable
#: set's engine (``solver.ensemble``) is for ``solution: extension`` only; numba's
#: implementations (its array functions, typed containers, random generators, polynomials,
#: ufunc loops) are for compiling: a start that loads everything from the cache imports
#: none of them (``numba_internals.lean_cache_loads``)
WATCHED = ("matplotlib", "dask", "distributed", "pyarrow", "pandas", "scipy.linalg", "mcap",
           "fuzzy_hdc_ros.solver.ensemble", "numba.np.arraymath", "numba.typed.typeddict",
           "numba.np.random.generator_core", "numba.np.polynomial.polynomial_core",
           "numba.np.npyimpl")  # fmt: skip


class Compiles(event.Listener):
    """The names of the functions numba compiles (the qualified name of the Python one)."""

    def __init__(self) -> None:
        self.names: list[str] = []

    def on_start(self, ev: event.Event) -> None:
        func = ev.data["dispatcher"].py_func
        self.names.append(f"{func.__module__}.{func.__qualname__}")

    def on_end(self, ev: event.Event) -> None:
        pass


def watched_modules() -> list[str]:
    return sorted(m for m in WATCHED if m in sys.modules)


def report(text: str) -> dict:
    """The probe's line in ``text`` (a process's stderr) as a dict; KeyError when absent."""
    for line in text.splitlines():
        if line.startswith(PREFIX):
            return json.loads(line[len(PREFIX) :])
    raise KeyError(f"no {PREFIX.strip()} line in: {text[-2000:]}")


def main() -> None:
    listener = Compiles()
    event.register("numba:compile", listener)

    def say() -> None:
        line = json.dumps({"compiled": listener.names, "modules": watched_modules()})
        print(PREFIX + line, file=sys.stderr, flush=True)

    atexit.register(say)
    module, sys.argv = sys.argv[1], [sys.argv[1], *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
