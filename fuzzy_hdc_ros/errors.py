"""Exceptions shared by all layers."""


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
