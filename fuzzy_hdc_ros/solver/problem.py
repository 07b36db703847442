"""The fuzzy Euler kernel's two arguments: a stepper's :class:`Problem` and a call's
:class:`Drive`.

Both are numba structrefs (a pointer to a struct of typed fields): passing one to the
compiled kernel costs about one microsecond, however many arrays it holds, where a tuple of
the same arrays is typed field by field on every call. The NamedTuples below name and
document the fields; :func:`problem` and :func:`drive` build the structrefs from them (with
``NUMBA_DISABLE_JIT=1``, the plain NamedTuples, which the kernel then reads the same way).
The arrays are shared, not copied: the kernel advances ``x``, ``aux`` and ``counts`` of the
stepper in place, and a caller that writes ``Drive.spar`` changes the next call's inputs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import config, njit, types
from numba.experimental import structref

from fuzzy_hdc_ros.models.signatures import MATRIX, STATE, VECTOR

INDEX = types.int64[::1]
COUNTS = types.int64[:, ::1]
WORK = types.float64[:, :, :, ::1]
SAMPLES = types.float64[:, :, :, ::1]
BRANCHES = types.int8[:, ::1]


class Problem(NamedTuple):
    """What a stepper fixes at construction: the state the kernel advances (in place), the
    model's packed parameters, the choice parameters, the codes of rule, method and fallback,
    and the scratch arrays of a call (no allocation per call)."""

    x: np.ndarray  #: (n, K, 2) state, advanced in place
    aux: np.ndarray  #: crisp auxiliary state of input_dynamics (empty: not called)
    counts: np.ndarray  #: (n, 3) int64 branch counts, accumulated
    params: np.ndarray  #: the model's packed parameters
    cparams: np.ndarray  #: choice parameters and linear_width's working values
    order: np.ndarray  #: int64 update order (semi-implicit)
    post_mask: np.ndarray  #: int64 (n,): post after component i (semi-implicit)
    inputs: np.ndarray  #: (n_in,) scratch: the inputs of the step
    work: np.ndarray  #: (3, n, K, 2) scratch: increment, x at the start of the call, probes
    row: np.ndarray  #: (K, 2) scratch of the probes
    taken: np.ndarray  #: int8 (n,) scratch: the branches of the step
    aux0: np.ndarray  #: scratch: aux at the start of the call
    counts0: np.ndarray  #: (n, 3) int64 scratch: counts at the start of the call
    cparams0: np.ndarray  #: scratch: cparams at the start of the call
    h: float  #: the step
    rule: int  #: a built-in rule code, or choice.USER
    method: int  #: kernel.EXPLICIT or kernel.SEMI_IMPLICIT
    fallback: int  #: kernel.FALLBACK_I or kernel.FALLBACK_G


class Drive(NamedTuple):
    """What one call runs on and writes besides the state: the input signals (kind codes
    and parameter rows of :mod:`.signals`) and the samples every ``sample_every`` steps
    (0: none; then ``samples`` and ``branches`` have length 0)."""

    kinds: np.ndarray  #: int64 (n_in,) signal kinds
    spar: np.ndarray  #: (n_in, signals.N_PARAMS) signal parameters
    sample_every: int
    samples: np.ndarray  #: (n_samples, n, K, 2)
    branches: np.ndarray  #: int8 (n_samples, n): the branch of each sampled step


_PROBLEM_TYPES = (
    STATE, VECTOR, COUNTS, VECTOR, VECTOR, INDEX, INDEX, VECTOR, WORK, MATRIX,
    types.int8[::1], VECTOR, COUNTS, VECTOR, types.float64, types.int64, types.int64,
    types.int64,
)  # fmt: skip
_DRIVE_TYPES = (INDEX, MATRIX, types.int64, SAMPLES, BRANCHES)


@structref.register
class ProblemType(types.StructRef):
    """The numba type of a :class:`Problem` structref."""


@structref.register
class DriveType(types.StructRef):
    """The numba type of a :class:`Drive` structref."""


class ProblemRef(structref.StructRefProxy):
    """A :class:`Problem` as a structref (built by :func:`problem`)."""


class DriveRef(structref.StructRefProxy):
    """A :class:`Drive` as a structref (built by :func:`drive`)."""


structref.define_boxing(ProblemType, ProblemRef)
structref.define_boxing(DriveType, DriveRef)
PROBLEM = ProblemType(list(zip(Problem._fields, _PROBLEM_TYPES, strict=True)))
DRIVE = DriveType(list(zip(Drive._fields, _DRIVE_TYPES, strict=True)))


@njit(PROBLEM(*_PROBLEM_TYPES), cache=True)
def _new_problem(
    x, aux, counts, params, cparams, order, post_mask, inputs, work, row, taken, aux0,
    counts0, cparams0, h, rule, method, fallback,
):  # fmt: skip
    p = structref.new(PROBLEM)
    p.x, p.aux, p.counts, p.params, p.cparams = x, aux, counts, params, cparams
    p.order, p.post_mask, p.inputs, p.work, p.row = order, post_mask, inputs, work, row
    p.taken, p.aux0, p.counts0, p.cparams0 = taken, aux0, counts0, cparams0
    p.h, p.rule, p.method, p.fallback = h, rule, method, fallback
    return p


@njit(DRIVE(*_DRIVE_TYPES), cache=True)
def _new_drive(kinds, spar, sample_every, samples, branches):
    d = structref.new(DRIVE)
    d.kinds, d.spar, d.sample_every, d.samples, d.branches = (
        kinds, spar, sample_every, samples, branches,
    )  # fmt: skip
    return d


def problem(fields: Problem) -> ProblemRef | Problem:
    """The kernel's Problem argument; TypeError (numba's "No matching definition") when an
    array is not of the declared dtype, dimensions and C layout."""
    return fields if config.DISABLE_JIT else _new_problem(*fields)


def drive(fields: Drive) -> DriveRef | Drive:
    """The kernel's Drive argument (TypeError as :func:`problem`)."""
    return fields if config.DISABLE_JIT else _new_drive(*fields)
