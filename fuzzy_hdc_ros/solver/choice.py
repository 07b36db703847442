"""The five choice functions of the seed paper's Section 4, one of ours, and how to add yours.

A choice function decides, per state component and per step, between the Euler branches
(i) ``x + g`` (uncertainty grows by width(g)) and (ii) ``x ⊖ (-1) g`` (it shrinks). It is a
numba function with the :data:`~fuzzy_hdc_ros.solver.signatures.CHOOSE` signature::

    @numba.njit(CHOOSE, cache=True)
    def my_rule(i, x, g, ii_exists, t, cparams):
        return 1 if ii_exists and t > 5.0 else 0

    register(ChoiceRule("late_certain", my_rule, "branch (ii) after t = 5 s"))

The built-in rules take the same arguments; the kernel inlines them (:func:`builtin_choose`),
so they carry no signature of their own: nothing of theirs compiles or loads from numba's
cache when this module imports (a start loads only its kernel).

"Uncertainty" is the width of the 0-level cut (the support), in the state's unit.
``cparams`` is ``[floor_0, ..., floor_{n-1}, v_small, W_0.., s_0.., r_0..]``: the per-state
uncertainty floors (state units: m, m/s, Pa, ...), the small-velocity threshold (m/s) of
rule 5, and the working values of :func:`linear_width` (the tracked width W_i, and the
kernel's probes s_i, r_i of the step; see there). By the convention of every model here,
state 0 is the position and state 1 the velocity.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.errors import InvalidInputError

POSITION, VELOCITY = 0, 1
#: rule codes: built-in rules are called directly by the kernel (no indirect call overhead)
USER, HUKUHARA, CORE_GROWTH, CERTAIN, FLOOR, FRICTION, LINEAR_WIDTH = 0, 1, 2, 3, 4, 5, 6


@njit(cache=True, inline="always")
def hukuhara(i, x, g, ii_exists, t, cparams):
    """Rule 1: always branch (i), the classical Hukuhara solution."""
    return 0


@njit(cache=True, inline="always")
def core_growth(i, x, g, ii_exists, t, cparams):
    """Rule 2: branch (i) while |core midpoint| grows, otherwise (ii)."""
    kc = x.shape[1] - 1
    m = 0.5 * (x[i, kc, 0] + x[i, kc, 1])
    dm = 0.5 * (g[i, kc, 0] + g[i, kc, 1])
    return 0 if abs(m + dm) > abs(m) else 1


@njit(cache=True, inline="always")
def certain(i, x, g, ii_exists, t, cparams):
    """Rule 3: branch (ii) whenever it exists ("as certain as possible")."""
    return 1


@njit(cache=True, inline="always")
def _keeps_floor(i, x, g, floor):
    # support width after branch (ii): (x_+ + g_-) - (x_- + g_+)
    return (x[i, 0, 1] + g[i, 0, 0]) - (x[i, 0, 0] + g[i, 0, 1]) >= floor


@njit(cache=True, inline="always")
def floor(i, x, g, ii_exists, t, cparams):
    """Rule 4: as rule 3, but branch (ii) only while the support width stays >= floor_i."""
    return 1 if _keeps_floor(i, x, g, cparams[i]) else 0


@njit(cache=True, inline="always")
def friction(i, x, g, ii_exists, t, cparams):
    """Rule 5: the velocity's uncertainty grows while |core v| < v_small; otherwise as rule 4
    (position and any other state never below its floor)."""
    if i == 1:
        kc = x.shape[1] - 1
        v = 0.5 * (x[1, kc, 0] + x[1, kc, 1])
        if abs(v) < cparams[x.shape[0]]:  # v_small, after the n floors
            return 0
    return 1 if _keeps_floor(i, x, g, cparams[i]) else 0


@njit(cache=True, inline="always")
def linear_width(i, x, g, ii_exists, t, cparams):
    """Ours: the branch whose support width follows the linearized width dynamics.

    The attainable set of ``x_i' = f_i`` has, to first order, the width dynamics
    ``W_i' = J_ii W_i + R_i``: the component's own sensitivity J_ii = df_i/dx_i acts with
    its sign (a damped state contracts its uncertainty), while the other components, the
    parameters and the inputs add theirs (R_i >= 0). The Euler branches change the width by
    ``+width(g)`` (i) or ``-width(g)`` (ii), both with every contribution of one sign. Before
    this rule chooses, the kernel evaluates the increment with x_i collapsed to each end of
    each cut (no other change): ``s_i = mid(g | x_i = upper) - mid(g | x_i = lower)`` is
    ``h J_ii w_i`` and ``r_i`` (their mean width) is ``h R_i``, both at the support. The rule
    keeps ``W_i`` (starting at the support width), advances it by
    ``s_i W_i / w_i + r_i`` and takes the branch whose new support width is nearer to it.
    No threshold: the physics sets the width. Where (ii) does not exist, the fallback acts.
    """
    n = x.shape[0]
    w = x[i, 0, 1] - x[i, 0, 0]
    wg = g[i, 0, 1] - g[i, 0, 0]
    slot = n + 1 + i
    big_w = cparams[slot]
    if big_w < 0.0:  # first step: the current width
        big_w = w
    s = cparams[slot + n]
    r = cparams[slot + 2 * n]
    big_w = max(big_w + (s * big_w / w if w > 0.0 else 0.0) + r, 0.0)
    cparams[slot] = big_w
    return 0 if abs(w + wg - big_w) <= abs(w - wg - big_w) else 1


@njit(cache=True, inline="always")
def builtin_choose(rule, i, x, g, ii_exists, t, cparams):
    """Dispatch a built-in rule code to its function. The built-in rules read the increment
    of component i only and never ``ii_exists`` (the kernel relies on both: it makes each
    increment right before its choice and checks (ii) only when it is picked)."""
    if rule == HUKUHARA:
        return hukuhara(i, x, g, ii_exists, t, cparams)
    if rule == CORE_GROWTH:
        return core_growth(i, x, g, ii_exists, t, cparams)
    if rule == CERTAIN:
        return certain(i, x, g, ii_exists, t, cparams)
    if rule == FLOOR:
        return floor(i, x, g, ii_exists, t, cparams)
    if rule == LINEAR_WIDTH:
        return linear_width(i, x, g, ii_exists, t, cparams)
    return friction(i, x, g, ii_exists, t, cparams)


@dataclass(frozen=True)
class ChoiceRule:
    """A named choice function (``paper_number``: its number in the seed paper's Section 4).

    ``code`` is the kernel's built-in rule code; user rules keep the default USER and get
    a kernel copy of their own that calls ``func`` directly (compiled on first use, then
    cached when ``func`` has a source file).
    """

    name: str
    func: object
    summary: str
    code: int = USER
    paper_number: int | None = None


_RULES: dict[str, ChoiceRule] = {}


def register(rule: ChoiceRule) -> ChoiceRule:
    """Make a rule available by name (CLI ``--choice``, node parameter ``choice``)."""
    _RULES[rule.name] = rule
    return rule


def unregister(name: str) -> None:
    """Forget a registered rule (steppers made with it keep it); the built-in ones stay."""
    rule = _RULES.get(name)
    if rule is not None and rule.code == USER:
        del _RULES[name]


for _rule in (
    ChoiceRule("hukuhara", hukuhara, "always branch (i)", HUKUHARA, paper_number=1),
    ChoiceRule(
        "core_growth", core_growth, "(i) while |core| grows, else (ii)", CORE_GROWTH, paper_number=2
    ),
    ChoiceRule("certain", certain, "(ii) whenever it exists", CERTAIN, paper_number=3),
    ChoiceRule("floor", floor, "(ii) unless support width < floor", FLOOR, paper_number=4),
    ChoiceRule(
        "friction", friction, "(i) for v at small |v|; floors elsewhere", FRICTION, paper_number=5
    ),
    ChoiceRule(
        "linear_width",
        linear_width,
        "the branch whose width follows the linearized width dynamics (ours)",
        LINEAR_WIDTH,
    ),
):
    register(_rule)


def names() -> list[str]:
    return list(_RULES)


def get(name: str) -> ChoiceRule:
    """Look a rule up by name or by the paper's number ('1'..'5')."""
    if name in _RULES:
        return _RULES[name]
    for rule in _RULES.values():
        if rule.paper_number is not None and name == str(rule.paper_number):
            return rule
    raise InvalidInputError(f"unknown choice function {name!r}; known: {', '.join(_RULES)}")


def pack_params(
    state_names: Sequence[str], floors: Mapping[str, float] | None = None, v_small: float = 0.0
) -> np.ndarray:
    """``[floor per state..., v_small, W.., s.., r..]`` with validation (thresholds are >= 0,
    finite); the working values of :func:`linear_width` start at -1 (W: unset) and 0."""
    floors = dict(floors or {})
    unknown = set(floors) - set(state_names)
    if unknown:
        raise InvalidInputError(f"floor given for unknown state(s): {', '.join(sorted(unknown))}")
    values = [float(floors.get(n, 0.0)) for n in state_names] + [float(v_small)]
    if not all(np.isfinite(v) and v >= 0.0 for v in values):
        raise InvalidInputError(f"choice thresholds must be finite and >= 0, got {values}")
    n = len(state_names)
    return np.array(values + [-1.0] * n + [0.0] * (2 * n))
