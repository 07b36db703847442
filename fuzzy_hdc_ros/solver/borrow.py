"""``borrowed(a)``: the same array without reference counting, for hot loops.

Numba reference-counts arrays passed to functions it cannot inline (first-class function
calls such as a model's rhs), with an atomic increment and decrement per call; at millions of
steps per second that was most of the kernel's time. A borrowed view has a null meminfo, so
those become no-ops. It is valid only while the owner array is alive: borrow arrays that the
caller owns for the whole call (arguments), never temporaries.
"""

from numba import config
from numba.core import cgutils
from numba.extending import intrinsic


def _identity(arr):
    """Plain Python (NUMBA_DISABLE_JIT=1): nothing is reference-counted by numba."""
    return arr


@intrinsic
def _borrowed(typingctx, arr):
    """A view of ``arr`` with null meminfo and parent (no reference counting)."""

    def codegen(context, builder, signature, args):
        ary = cgutils.create_struct_proxy(arr)(context, builder, value=args[0])
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    return arr(arr), codegen


borrowed = _identity if config.DISABLE_JIT else _borrowed
