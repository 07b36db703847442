"""Models by name (CLI ``--model``, node parameter ``model``)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from fuzzy_hdc_ros.errors import InvalidInputError

if TYPE_CHECKING:  # the names import without numba (numba_internals.kernel_cached)
    from fuzzy_hdc_ros.models.base import ModelSpec

#: name -> module defining ``MODEL`` (imported on first use)
MODULES = {
    "dry_friction": "fuzzy_hdc_ros.models.dry_friction",
    "hdc": "fuzzy_hdc_ros.models.hdc",
}
#: the model of ``hdc_node``, ``fuzzy-hdc simulate`` and a sweep scenario that name none: the
#: cylinder (the paper's dry friction is ``model: dry_friction``)
DEFAULT = "hdc"


def names() -> list[str]:
    return list(MODULES)


def get(name: str) -> ModelSpec:
    if name not in MODULES:
        raise InvalidInputError(f"unknown model {name!r}; known: {', '.join(MODULES)}")
    return importlib.import_module(MODULES[name]).MODEL
