"""The one place that uses numba internals, with a version check and the public fallback.

- :func:`borrowed` gives an array view without reference counting (null meminfo), so that
  the kernel's loop over a structref's arrays pays no atomic increment and decrement per
  array per call of a model hook. It is used only for the numba versions in
  :data:`CHECKED` and when ``FUZZY_HDC_NUMBA_INTERNALS`` is not ``0``; otherwise it is the
  identity (the public path; ``test/integration/test_kernel_processes.py`` compares the two
  bit for bit). With ``NUMBA_DISABLE_JIT=1`` the kernel is plain Python and it does not
  apply.
- :func:`kernel_cached` reads numba's cache index before any kernel is imported (so that a
  first start can say it is compiling): under the same conditions, else None.
- :func:`load_target` imports numba's array implementations with ``scipy.linalg`` hidden,
  so that a start does not import scipy.linalg for nothing.
- :func:`lean_cache_loads` lets numba load a cached function without first refreshing its
  compiler's registries (what a compile needs, and refreshes itself), under the same
  conditions as :func:`borrowed`; installed when this module imports.
- numba itself is imported here first (:func:`_import_numba`) with ``scipy`` and, when no
  coverage measurement runs in the process, ``coverage`` hidden: numba's import loads them
  only for a version check and for its coverage plugin.
"""

from __future__ import annotations

import importlib.abc
import os
import sys
import types as pytypes
from pathlib import Path
from typing import Any


class _Hidden(importlib.abc.MetaPathFinder):
    """While on ``sys.meta_path``: the named packages and their submodules do not import."""

    def __init__(self, *names: str) -> None:
        self.names = names

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> None:
        if any(fullname == n or fullname.startswith(n + ".") for n in self.names):
            raise ModuleNotFoundError(f"{fullname} hidden while numba loads", name=fullname)


#: set in the processes that coverage measures (pytest-cov's subprocesses, coverage's own
#: ``COVERAGE_PROCESS_START``): numba's coverage plugin is wanted there
COVERAGE_ENV = ("COVERAGE_PROCESS_START", "COV_CORE_SOURCE")


def quiet_imports(modules: Any = sys.modules, environ: Any = os.environ) -> tuple[str, ...]:
    """What :func:`_import_numba` hides: ``scipy`` (numba's import checks its version only;
    what uses it imports it when called) unless it is imported already, and ``coverage``
    (numba's import registers its coverage plugin when it is importable) unless it is
    imported already or a coverage measurement of this process is set up in ``environ``."""
    names = [] if "scipy" in modules else ["scipy"]
    if "coverage" not in modules and not any(environ.get(k) for k in COVERAGE_ENV):
        names.append("coverage")
    return tuple(names)


def _import_numba() -> None:
    """``import numba`` with :func:`quiet_imports` hidden (both import normally afterwards;
    numba without them is numba when they are not installed). Part of a warm start's time
    (docs/NODE.md, First start)."""
    if "numba" in sys.modules:
        return
    hidden = _Hidden(*quiet_imports())
    sys.meta_path.insert(0, hidden)
    try:
        import numba  # noqa: F401
    finally:
        sys.meta_path.remove(hidden)


_import_numba()

import numba  # noqa: E402
from numba import config, njit  # noqa: E402

#: numba (major, minor) versions whose internals these helpers were checked against
CHECKED = ((0, 68),)


def _version() -> tuple[int, int]:
    major, minor = numba.__version__.split(".")[:2]
    return int(major), int(minor)


#: whether the internal fast paths are used in this process
ENABLED = (
    not config.DISABLE_JIT
    and _version() in CHECKED
    and os.environ.get("FUZZY_HDC_NUMBA_INTERNALS", "1") != "0"
)


@njit(cache=True, inline="always")
def _identity(arr):
    """The public path: the array itself (reference counted as numba always does)."""
    return arr


def _make_borrowed() -> Any:
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def _borrowed(typingctx, arr):
        """A view of ``arr`` with null meminfo and parent (no reference counting). Valid
        only while the owner array is alive: borrow arguments, never temporaries."""

        def codegen(context, builder, signature, args):
            ary = cgutils.create_struct_proxy(arr)(context, builder, value=args[0])
            ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
            ary.parent = cgutils.get_null_value(ary.parent.type)
            return ary._getvalue()

        return arr(arr), codegen

    return _borrowed


borrowed = _make_borrowed() if ENABLED else _identity


def lean_cache_loads() -> bool:
    """Make numba's cache loads skip the refresh of its typing and target registries;
    returns whether they do (only when the internals are :data:`ENABLED`).

    numba 0.68's ``Cache.load_overload`` calls ``target_context.refresh()`` before it reads
    an entry: the first one in a process imports some forty modules of implementations
    (``CPUContext.load_additional_registries``: linear algebra, random generators,
    polynomials, typed containers, ...), installs them into both contexts and runs the
    ``numba_extensions`` entry points, a large part of a warm start. Loading a cached
    library needs none of it but numba's runtime (NRT), which the cached code links
    against: the load initializes that and reads the entry as numba does. Every compile
    refreshes both contexts itself (``numba.core.compiler.CompilerBase``), and so does a
    lowering that misses an implementation (``BaseContext.get_function``): a later compile,
    a cache miss included, finds the registries as without this.
    """
    if not ENABLED:
        return False
    from numba.core import caching
    from numba.core.runtime import rtsys

    cache = caching.Cache
    if getattr(cache.load_overload, "lean", False):
        return True

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        rtsys.initialize(target_context)  # idempotent; what the cached code calls
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)

    load_overload.lean = True  # type: ignore[attr-defined]
    cache.load_overload = load_overload
    return True


lean_cache_loads()


def _stand_in(path: Path, name: str) -> pytypes.FunctionType | None:
    """A function object that numba's cache locates as top-level ``def name`` of ``path``
    (its file and first line; the body is not compiled from the file)."""
    lines = path.read_text().splitlines()
    line = next((i + 1 for i, t in enumerate(lines) if t.startswith(f"def {name}(")), None)
    if line is None:
        return None
    code = compile(f"def {name}(): pass", str(path), "exec", dont_inherit=True)
    body = next(c for c in code.co_consts if isinstance(c, pytypes.CodeType))
    return pytypes.FunctionType(body.replace(co_firstlineno=line), {})


def kernel_cached() -> tuple[bool, str] | None:
    """``(cached, cache_dir)``: whether numba's on-disk cache holds a valid entry of the
    kernel of every packaged model (:func:`.kernel.kernel_for`, the built-in rules) for
    this CPU, and where numba keeps them, answered in milliseconds without importing (and
    so compiling) a kernel or a model; None when the internals are not :data:`ENABLED` or
    moved (the caller then falls back to elapsed time).

    It reads each index the way numba does (``numba.core.caching.FunctionCache`` on a
    stand-in for the step loop under the kernel copy's name, :mod:`.kernel_names`). What
    numba 0.68 checks: the cache directory (``NUMBA_CACHE_DIR`` if set, else a writable
    ``__pycache__`` next to the source, else the user-wide cache), the index's numba
    version, the source's stamp and, per entry,
    the CPU (target triple, CPU name and features) and the function's bytecode.
    """
    if not ENABLED:
        return None
    try:
        from numba.core.caching import FunctionCache
        from numba.core.registry import cpu_target

        from fuzzy_hdc_ros.models.registry import MODULES
        from fuzzy_hdc_ros.solver.kernel_names import KERNEL_FILE, model_kernel_name

        magic = cpu_target.target_context.codegen().magic_tuple()
        func = _stand_in(KERNEL_FILE, "_integrate")
        cached, where = True, ""
        for module in MODULES.values():
            name = model_kernel_name(module)
            if func is None or name is None:
                return None
            func.__qualname__ = name
            cache = FunctionCache(func)
            index = cache._cache_file._load_index()
            cached = cached and any(key[1] == magic for key in index)
            where = str(cache.cache_path)
        return cached, where
    except Exception:  # an internal that moved: the public fallback
        return None


def load_target() -> bool:
    """Import ``numba.np.arraymath`` (what numba's first compile imports) with
    ``scipy.linalg`` hidden (all of ``scipy`` while it is not imported: see
    :func:`_import_numba`); returns whether it did (only when the internals are
    :data:`ENABLED` and neither module is imported yet).

    numba 0.68's arraymath imports ``scipy.linalg.cython_blas`` at import only to set
    ``_HAVE_BLAS``, which picks numba's ``np.correlate``/``np.convolve`` implementation (a
    BLAS dot or a loop). Importing ``scipy.linalg`` (and through it ``numpy.f2py``,
    ``numpy.testing``, ``pydoc``...) is a large part of a warm start's imports (README.md,
    start section), for functions no kernel here uses. Everything else in numba calls
    ``ensure_blas`` lazily and imports scipy.linalg then, as without this. Call it before
    anything compiles and before other Python threads import (the hiding is process-wide
    while it lasts); a start whose functions all load from the cache does not need it
    (:func:`lean_cache_loads`).
    """
    if not ENABLED or "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return False
    hidden = _Hidden("scipy.linalg" if "scipy" in sys.modules else "scipy")
    sys.meta_path.insert(0, hidden)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(hidden)
    return True
