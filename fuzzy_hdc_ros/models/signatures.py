"""The compiled interface of a model: first-class function signatures of its hooks.

Any ``@numba.njit(SIG, cache=True)`` function with one of these signatures can be given to
the solver kernel; declaring the signature explicitly is what lets the compiled kernel be
cached on disk and still call model functions.

State arrays are float64 ``(n_states, K, 2)``, C-contiguous: ``x[i, k] = [lower, upper]`` of
state i at level r_k. ``params`` is the model's packed parameter vector
(``ModelParams.pack(levels, dt)``).
"""

from numba import njit, types

STATE = types.float64[:, :, ::1]
VECTOR = types.float64[::1]
MATRIX = types.float64[:, ::1]

#: rhs(t, x, inputs, params, comp, out): write f(t, x) into out[comp] (all states if comp < 0).
RHS = types.void(types.float64, STATE, VECTOR, VECTOR, types.int64, STATE)

#: post(x, params, comp) -> number of corrections: the model's constraints (end stops,
#: floors), applied by the kernel right after component ``comp`` was updated (semi-implicit
#: method: once per component, so later components see constrained values) or after all
#: of them (comp = -1: explicit method, and once when a Stepper is built).
POST = types.int64(STATE, VECTOR, types.int64)

#: input_dynamics(inputs, aux, params): called once per step before the rhs, with the raw
#: inputs of the step (held over the step). It may replace inputs by the outputs of crisp
#: auxiliary dynamics (e.g. a valve spool following the command) and advances the crisp
#: auxiliary state ``aux`` (``ModelSpec.aux_names``) to the end of the step.
INPUT_DYNAMICS = types.void(VECTOR, VECTOR, VECTOR)

RHS_T = types.FunctionType(RHS)
POST_T = types.FunctionType(POST)
INPUT_DYNAMICS_T = types.FunctionType(INPUT_DYNAMICS)


@njit(cache=True, inline="always")
def pairs(x, out):
    """Whether both state arrays have the layout's last axis of 2 (always, by the contract):
    a level loop behind ``if pairs(x, out)`` is compiled for a known stride of the levels
    (16 bytes), so that it can be vectorized; otherwise that stride is a runtime value."""
    return x.shape[2] == 2 and out.shape[2] == 2


@njit(POST, cache=True, inline="always")
def no_post(x, params, comp):
    """A ``post`` hook that changes nothing (inlined: a kernel calling it pays no call)."""
    return 0


@njit(INPUT_DYNAMICS, cache=True)
def no_input_dynamics(inputs, aux, params):
    """An ``input_dynamics`` hook that changes nothing (inputs act directly)."""
    return
