"""The one place that uses numba internals, with a version check and the public fallback.

Two speed-ups rely on numba details that are not public API:

- :func:`borrowed` gives an array view without reference counting (null meminfo), so that
  the kernel's calls to first-class model functions do not pay an atomic increment and
  decrement per array per call;
- :func:`entry_point` and :class:`FunctionAddress` call the kernel's compiled overload
  directly, with the model and rule functions' addresses resolved once
  (``numba.experimental.function_type._get_wrapper_address``), instead of going through the
  dispatcher, which types every first-class function argument on every call.

Both are used only for the numba versions in :data:`CHECKED` (the equality tests in
``test/unit/test_solver.py`` compare them with the public path bit for bit) and when
``FUZZY_HDC_NUMBA_INTERNALS`` is not ``0``. Otherwise :func:`borrowed` is the identity and
:func:`entry_point` returns None, so the Stepper calls the numba dispatcher (the public path).
With ``NUMBA_DISABLE_JIT=1`` the kernel is plain Python and neither applies.

A third, :func:`kernel_cached`, reads numba's cache index before the kernel is imported (so
that a first start can say it is compiling): under the same conditions, else None. A fourth,
:func:`load_target`, imports numba's array implementations with ``scipy.linalg`` hidden, so
that a start does not import scipy.linalg for nothing (the entry points call it first).
What the fast paths gain is measured by ``make bench WORKLOAD=hdc`` (docs/BENCHMARKS.md, rows
``hdc.call.*``).
"""

from __future__ import annotations

import importlib.abc
import os
import sys
import types as pytypes
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba import config, njit, types

#: numba (major, minor) versions whose internals these helpers were checked against
CHECKED = ((0, 68),)


def _version() -> tuple[int, int]:
    major, minor = numba.__version__.split(".")[:2]
    return int(major), int(minor)


def _get_wrapper_address() -> Any:
    try:
        from numba.experimental.function_type import _get_wrapper_address as get
    except ImportError:
        return None
    return get


_GET_ADDRESS = _get_wrapper_address()
#: whether the internal fast paths are used in this process
ENABLED = (
    not config.DISABLE_JIT
    and _version() in CHECKED
    and _GET_ADDRESS is not None
    and os.environ.get("FUZZY_HDC_NUMBA_INTERNALS", "1") != "0"
)


class FunctionAddress(types.WrapperAddressProtocol):
    """A jitted function as a first-class function value with its address resolved once."""

    def __init__(self, func: Any, sig: Any) -> None:
        self.func = func
        self._sig = sig
        self._addr = _GET_ADDRESS(func, sig)

    def __wrapper_address__(self) -> int:
        return self._addr

    def signature(self) -> Any:
        return self._sig


def entry_point(dispatcher: Any) -> Any | None:
    """The compiled entry point of a dispatcher with exactly one overload, else None (and
    None whenever the internals are not :data:`ENABLED`).

    It does no type checks: pass exactly the argument types of that overload.
    """
    if not ENABLED:
        return None
    overloads = getattr(dispatcher, "overloads", None)
    if not overloads or len(overloads) != 1:
        return None
    return getattr(next(iter(overloads.values())), "entry_point", None)


def is_array(a: Any, dtype: type, ndim: int) -> bool:
    """``a`` is a C-contiguous, aligned ndarray of that dtype and ndim (what the kernel's
    signature unboxes without checks)."""
    return (
        type(a) is np.ndarray
        and a.dtype == dtype
        and a.ndim == ndim
        and a.flags.c_contiguous
        and a.flags.aligned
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


#: the kernel whose cache entry stands for the set (it takes most of the compile time)
KERNEL = (Path(__file__).with_name("kernel.py"), "integrate")


def _function(path: Path, name: str) -> pytypes.FunctionType | None:
    """A function object for top-level ``def name`` of ``path`` (compiled, not executed)."""
    code = compile(path.read_bytes(), str(path), "exec", dont_inherit=True)
    for const in code.co_consts:
        if isinstance(const, pytypes.CodeType) and const.co_name == name:
            return pytypes.FunctionType(const, {})
    return None


def kernel_cached() -> tuple[bool, str] | None:
    """``(cached, cache_dir)``: whether numba's on-disk cache holds a valid entry of the
    solver kernel for this CPU, and where numba keeps it, answered in milliseconds without
    importing (and so compiling) the kernel; None when the internals are not :data:`ENABLED`
    or moved (the caller then falls back to elapsed time).

    It reads the index the way numba does (``numba.core.caching.FunctionCache`` on a function
    object made from the kernel's source). What numba 0.68 checks: the cache directory
    (``NUMBA_CACHE_DIR`` if set, else a writable ``__pycache__`` next to the source, else the
    user-wide cache), the index's numba version, the source's content hash (not its mtime,
    so copies made by pip or colcon stay valid) and, per entry, the CPU (target triple, CPU
    name and features) and the function's bytecode.
    """
    if not ENABLED:
        return None
    try:
        from numba.core.caching import FunctionCache
        from numba.core.registry import cpu_target

        func = _function(*KERNEL)
        if func is None:
            return None
        cache = FunctionCache(func)
        index = cache._cache_file._load_index()
        magic = cpu_target.target_context.codegen().magic_tuple()
        return any(key[1] == magic for key in index), str(cache.cache_path)
    except Exception:  # an internal that moved: the public fallback
        return None


class _Hidden(importlib.abc.MetaPathFinder):
    """While on ``sys.meta_path``: the named packages and their submodules do not import."""

    def __init__(self, *names: str) -> None:
        self.names = names

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> None:
        if any(fullname == n or fullname.startswith(n + ".") for n in self.names):
            raise ModuleNotFoundError(f"{fullname} hidden while numba loads", name=fullname)


def load_target() -> bool:
    """Import ``numba.np.arraymath`` (what numba's first compile or cache load imports) with
    ``scipy.linalg`` hidden; returns whether it did (only when the internals are
    :data:`ENABLED` and neither module is imported yet).

    numba 0.68's arraymath imports ``scipy.linalg.cython_blas`` at import only to set
    ``_HAVE_BLAS``, which picks numba's ``np.correlate``/``np.convolve`` implementation (a
    BLAS dot or a loop). Importing ``scipy.linalg`` (and through it ``numpy.f2py``,
    ``numpy.testing``, ``pydoc``...) is a large part of a warm start's imports (README.md,
    start section), for functions no kernel here uses. Everything else in numba calls
    ``ensure_blas`` lazily and imports scipy.linalg then, as without this. Call it first
    thing in a process, before other threads import (the hiding is process-wide while it
    lasts).
    """
    if not ENABLED or "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return False
    hidden = _Hidden("scipy.linalg")
    sys.meta_path.insert(0, hidden)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(hidden)
    return True
