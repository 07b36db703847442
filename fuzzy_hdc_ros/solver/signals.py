"""Input profiles u(t): parsed from text (``sin``, ``const:X``, ``step:T,AFTER[,BEFORE]``,
``sine:AMP,FREQ[,OFFSET]``, ``square:AMP,FREQ[,OFFSET]``, ``chirp:AMP,F0,F1,T[,OFFSET]``)
and evaluated by a numba kernel. Frequencies in Hz, times in s.

``sin`` (or ``sine``) alone is the seed paper's ``u(t) = sin(t)`` (angular frequency
1 rad/s); with parameters a sine needs both amplitude and frequency (``sine:0.4`` is an error,
not a silent 1/(2 pi) Hz). :data:`SYNTAX` is the one description of the syntax (``fuzzy-hdc
help profiles`` prints it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.errors import InvalidInputError

CONST, STEP, SINE, SQUARE, CHIRP = 0, 1, 2, 3, 4
N_PARAMS = 5

#: kind -> (code, parameter names, defaults for the trailing optional ones)
_KINDS: dict[str, tuple[int, tuple[str, ...], tuple[float, ...]]] = {
    "const": (CONST, ("value",), ()),
    "step": (STEP, ("time", "after", "before"), (0.0,)),
    "sine": (SINE, ("amplitude", "frequency", "offset"), (0.0,)),
    "square": (SQUARE, ("amplitude", "frequency", "offset"), (0.0,)),
    "chirp": (CHIRP, ("amplitude", "f0", "f1", "duration", "offset"), (0.0,)),
}
_ALIASES = {"sin": "sine"}
#: ``sin`` / ``sine`` without parameters: sin(t), the seed paper's input
PAPER_SINE = (1.0, 1 / (2 * math.pi))

SYNTAX = """\
Input profiles (fuzzy-hdc command PROFILE, fuzzy-hdc simulate --input/--disturbance PROFILE):
  const:X                      X for ever
  step:T,AFTER[,BEFORE]        BEFORE (default 0) until T s, then AFTER
  sine:AMP,FREQ[,OFFSET]       AMP sin(2 pi FREQ t) + OFFSET (default 0); FREQ in Hz
  square:AMP,FREQ[,OFFSET]     +AMP for the first half of each 1/FREQ period, then -AMP;
                               plus OFFSET (default 0)
  chirp:AMP,F0,F1,T[,OFFSET]   a sine whose frequency sweeps linearly from F0 to F1 Hz
                               over T s, then repeats; plus OFFSET (default 0)
  sin                          sin(t), the seed paper's input (= sine:1,0.159155)
Times in s, frequencies in Hz, t from the first sample (simulate: model time). A sine with
parameters needs AMP and FREQ: sine:0.4 is an error.
Examples: const:0.5  step:1,0.5  sine:0.8,2  square:0.5,1  chirp:0.5,0.1,5,10  sine:0.2,1,0.1
"""


@dataclass(frozen=True)
class Signal:
    """One input profile: a kind code and its parameter row."""

    kind: int
    params: np.ndarray
    text: str

    def __call__(self, t: float) -> float:
        return float(value(self.kind, self.params.reshape(1, -1), 0, float(t)))


def parse(text: str) -> Signal:
    """Parse a profile such as ``const:0.5`` or ``sine:0.8,2``; InvalidInputError if bad."""
    name, _, rest = text.strip().partition(":")
    name = _ALIASES.get(name.lower(), name.lower())
    if name not in _KINDS:
        raise InvalidInputError(
            f"unknown input profile {text!r}; use one of sin, {', '.join(_KINDS)} (e.g. const:0.5)"
        )
    code, pnames, defaults = _KINDS[name]
    try:
        vals = [float(v) for v in rest.split(",")] if rest.strip() else []
    except ValueError:
        raise InvalidInputError(f"profile {text!r}: parameters must be numbers") from None
    if name == "sine" and not vals:
        vals = list(PAPER_SINE)
    n_req = len(pnames) - len(defaults)
    if not n_req <= len(vals) <= len(pnames):
        opt = "".join(f"[,{n}]" for n in pnames[n_req:])
        raise InvalidInputError(
            f"profile {text!r}: expected {name}:{','.join(pnames[:n_req])}{opt} "
            "(frequencies in Hz, times in s; see fuzzy-hdc help profiles)"
        )
    vals += list(defaults[len(vals) - n_req :])
    if not all(math.isfinite(v) for v in vals):
        raise InvalidInputError(f"profile {text!r}: parameters must be finite")
    if (name in ("sine", "square") and vals[1] <= 0) or (name == "chirp" and vals[3] <= 0):
        raise InvalidInputError(f"profile {text!r}: frequency and duration must be > 0")
    row = np.zeros(N_PARAMS)
    row[: len(vals)] = vals
    return Signal(code, row, text)


def constant(x: float) -> Signal:
    return parse(f"const:{x!r}")


@njit(cache=True)
def value(kind: int, par: np.ndarray, row: int, t: float) -> float:
    """u(t) for the profile in row ``row`` of the parameter matrix ``par``."""
    p0, p1, p2, p3, p4 = par[row, 0], par[row, 1], par[row, 2], par[row, 3], par[row, 4]
    if kind == CONST:
        return p0
    if kind == STEP:
        return p1 if t >= p0 else p2
    if kind == SINE:
        return p0 * math.sin(2.0 * math.pi * p1 * t) + p2
    if kind == SQUARE:
        ph = p1 * t - math.floor(p1 * t)
        return (p0 if ph < 0.5 else -p0) + p2
    # CHIRP: linear sweep f0 -> f1 over `duration`, then repeats
    tt = t - p3 * math.floor(t / p3)
    return p0 * math.sin(2.0 * math.pi * (p1 * tt + 0.5 * (p2 - p1) / p3 * tt * tt)) + p4


def pack(signals: list[Signal]) -> tuple[np.ndarray, np.ndarray]:
    """Kind codes and the (n, N_PARAMS) parameter matrix for the kernel."""
    kinds = np.array([s.kind for s in signals], dtype=np.int64)
    params = np.zeros((len(signals), N_PARAMS))
    for j, s in enumerate(signals):
        params[j] = s.params
    return kinds, params
