"""The bag layer's own errors and warnings (the errors are ``FuzzyHdcError``, one line each)."""

from __future__ import annotations

from fuzzy_hdc_ros.errors import FuzzyHdcError


class BagError(FuzzyHdcError):
    """Base class of bag errors: the message is one line meant for the user."""


class BagFormatError(BagError):
    """The file is not an MCAP file, or it is damaged beyond recovery."""


class BagWriteError(BagError):
    """The bag could not be created or written (unwritable path, full disk, ...)."""


class BagExistsError(BagWriteError):
    """The bag file exists and overwriting it was not asked for."""


class TypeNotFoundError(BagError):
    """A message type is not installed (no Python module or no ``.msg`` definition)."""


class BagDamageWarning(UserWarning):
    """Part of a bag was damaged or missing and was skipped; the message says what."""
