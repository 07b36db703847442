"""Calling the compiled kernel with little Python overhead (one node tick = one call).

A numba dispatcher call with first-class function arguments spends about 200 us in Python
per call (measured: 233 us for a call that runs zero steps): it types every argument (a new
``FunctionType`` for each function) and looks up the wrapper address of each jitted
function (``get_compile_result``) every time. At 100 steps per tick that is more than the
arithmetic. The fast path calls the compiled overload's entry point directly (the kernel
has one explicit signature, so there is nothing to resolve) with the functions wrapped as
:class:`FunctionAddress` objects whose address is looked up once: 16 us per call. Same
machine code, bit-identical results (``test_solver.py`` checks it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import types
from numba.experimental.function_type import _get_wrapper_address


class FunctionAddress(types.WrapperAddressProtocol):
    """A jitted function as a first-class function value with its address resolved once."""

    def __init__(self, func: Any, sig: Any) -> None:
        self.func = func
        self._sig = sig
        self._addr = _get_wrapper_address(func, sig)

    def __wrapper_address__(self) -> int:
        return self._addr

    def signature(self) -> Any:
        return self._sig


def entry_point(dispatcher: Any) -> Any | None:
    """The compiled entry point of a dispatcher with exactly one overload, else None.

    It does no type checks: pass exactly the argument types of that overload.
    """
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
