"""What the bag commands print besides their result: warnings and unchecked CRCs, one line each."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def warnings_as_lines() -> Iterator[None]:
    """Print every warning raised in the block at once as one ``warning: ...`` line on
    stderr (each text once); deprecation warnings of imported modules are left out."""
    seen: set[str] = set()

    def show(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
        text = str(message).splitlines()[0] if str(message) else category.__name__
        if text not in seen:
            seen.add(text)
            print(f"warning: {text}", file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        for category in (DeprecationWarning, PendingDeprecationWarning):
            warnings.filterwarnings("ignore", category=category)
        warnings.showwarning = show
        yield


def print_unchecked(reader: Any, hint: str = "") -> None:
    """One ``note:`` line on stderr naming what the reader could not verify (nothing when it
    verified everything)."""
    missing = reader.integrity.unchecked()
    if missing:
        print(f"note: not verified: {'; '.join(missing)}{hint}", file=sys.stderr)
