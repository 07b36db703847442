"""First-class function signatures that plug models and choice rules into the solver kernel.

Any ``@numba.njit(SIG, cache=True)`` function with one of these signatures can be passed to
:func:`fuzzy_hdc_ros.solver.kernel.integrate`; declaring the signature explicitly is what
lets the compiled kernel be cached on disk and still call user functions.

State arrays are float64 ``(n_states, K, 2)``, C-contiguous: ``x[i, k] = [lower, upper]`` of
state i at level r_k.
"""

from numba import types

STATE = types.float64[:, :, ::1]
VECTOR = types.float64[::1]
MATRIX = types.float64[:, ::1]

#: rhs(t, x, inputs, params, comp, out): write f(t, x) into out[comp] (all states if comp < 0).
RHS = types.void(types.float64, STATE, VECTOR, VECTOR, types.int64, STATE)

#: choose(i, x, g, ii_exists, t, cparams) -> 0 for branch (i) x + g, 1 for branch (ii).
#: ``g`` is the increment h*f of the step; a rule that returns 1 when ii_exists is False
#: falls back to branch (i).
CHOOSE = types.int64(types.int64, STATE, STATE, types.boolean, types.float64, VECTOR)

#: post(x, params) -> number of corrections: constraints applied after each step (end stops).
POST = types.int64(STATE, VECTOR)

RHS_T = types.FunctionType(RHS)
CHOOSE_T = types.FunctionType(CHOOSE)
POST_T = types.FunctionType(POST)
