"""Exceptions shared by all layers, and the hint their messages give for a misspelt name."""

import difflib
from collections.abc import Iterable


class FuzzyHdcError(Exception):
    """Base class of this package's errors."""


class InvalidInputError(FuzzyHdcError, ValueError):
    """A parameter, initial value or option is out of its valid range."""


class DivergenceError(FuzzyHdcError, ArithmeticError):
    """The integration produced a non-finite state."""

    def __init__(self, t: float, state: str, message: str | None = None) -> None:
        self.t = t
        self.state = state
        super().__init__(message or f"model diverged at t = {t:.6g} s: {state} is not finite")


def closest_hint(name: str, known: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the known name closest to ``name`` (difflib), or ''."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def unknown_names(unknown: Iterable[str], known: Iterable[str]) -> str:
    """``'a' (did you mean 'b'?), 'c'``: each unknown name with its closest known one."""
    known = list(known)
    return ", ".join(f"{n!r}{closest_hint(n, known)}" for n in sorted(unknown))
