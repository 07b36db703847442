"""Errors of the bag layer; all are :class:`fuzzy_hdc_ros.errors.FuzzyHdcError`."""

from __future__ import annotations

from fuzzy_hdc_ros.errors import FuzzyHdcError


class BagError(FuzzyHdcError):
    """Base class of bag errors: the message is one line meant for the user."""


class BagFormatError(BagError):
    """The file is not an MCAP file, or it is damaged beyond recovery."""


class BagWriteError(BagError):
    """The bag could not be created or written (unwritable path, full disk, ...)."""


class TypeNotFoundError(BagError):
    """A message type is not installed (no Python module or no ``.msg`` definition)."""
