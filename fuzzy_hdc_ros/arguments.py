"""Command-line parsing shared by the entry points (``fuzzy-hdc``, ``hdc_multi``, the studies'
scripts): errors in one line, negative numbers as option values (argparse prints a usage
dump and takes ``-1e-3`` for an option)."""

from __future__ import annotations

import argparse
import re

#: a negative number as an option's value (argparse's own pattern has no exponent, no inf)
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-inf(inity)?$", re.IGNORECASE)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single line (no usage dump), exit code 2, and
    where a negative number after an option that takes one value is that value
    (``--duration -1``, ``--final -0.5``), also in a parser with an option that looks like a
    negative number (``command -1``, which argparse would otherwise take it for)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[no-untyped-def]
        if args is not None:
            args = self._negative_values_joined(list(args))
        return super().parse_known_args(args, namespace)

    def _negative_values_joined(self, args: list[str]) -> list[str]:
        """``OPTION -N`` -> ``OPTION=-N`` where OPTION takes exactly one value."""
        out: list[str] = []
        for arg in args:
            prev = out[-1] if out else ""
            action = self._option_string_actions.get(prev)
            if action is not None and action.nargs is None and NEGATIVE_NUMBER.match(arg):
                out[-1] = f"{prev}={arg}"
            else:
                out.append(arg)
        return out
