"""Content-addressed scenario results: one ``.npz`` file per finished scenario.

The key is a hash of the normalized scenario (its result-deciding keys) and the package
version, so a result is found again by whoever asks for the same scenario, and a new
version never reuses an old one. Files are written to a temporary name and renamed, so a
killed process leaves whole results or none. There is no fsync: after an operating-system
crash a file may be damaged, and a file that cannot be read counts as missing (computed
again by the next run).
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import fuzzy_hdc_ros
from fuzzy_hdc_ros.offline.sweep.keys import hashed

#: the layout of a stored result; part of the key
FORMAT = 1
_ARRAYS = ("t", "support", "core")
_EMPTY = np.zeros(0)


def scenario_key(scenario: Mapping[str, Any], version: str | None = None) -> str:
    """The store key: sha256 of the canonical JSON of the scenario, version and format."""
    doc = {
        "format": FORMAT,
        "version": version or fuzzy_hdc_ros.__version__,
        "scenario": hashed(scenario),
    }
    blob = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


@dataclass(frozen=True)
class Stored:
    """A stored result: its metadata and the sampled support and core bounds (S, n, 2)."""

    key: str
    meta: dict[str, Any]
    t: np.ndarray
    support: np.ndarray
    core: np.ndarray

    @property
    def state_names(self) -> list[str]:
        return list(self.meta.get("state_names", []))


class Store:
    """A directory of results, ``ROOT/<key[:2]>/<key>.npz``; counts its reads and writes."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.reads = 0
        self.writes = 0
        self._dirs: set[Path] = set()

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.npz"

    def has(self, key: str) -> bool:
        """A readable result for ``key`` is stored (its metadata is read, not its arrays)."""
        return self.read(key, arrays=False) is not None

    def read(self, key: str, arrays: bool = True) -> Stored | None:
        """The stored result, None if there is none (or it cannot be read); without
        ``arrays`` only the metadata (the arrays are then empty)."""
        path = self.path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                data = {name: z[name] if arrays else _EMPTY for name in _ARRAYS}
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            return None
        if meta.get("key") != key:
            return None
        self.reads += 1
        return Stored(key, meta, **data)

    def write(self, key: str, scenario: Mapping[str, Any], result: Mapping[str, Any]) -> Path:
        """Store one scenario's result (:func:`.scenario.run`'s dict) atomically."""
        meta = {
            "key": key,
            "version": fuzzy_hdc_ros.__version__,
            "scenario": hashed(scenario),
            **result["meta"],
        }
        n = 0 if "support" not in result else result["support"].shape[1]
        arrays = {
            name: np.asarray(result.get(name, np.zeros((0,) if name == "t" else (0, n, 2))))
            for name in _ARRAYS
        }
        path = self.path(key)
        if path.parent not in self._dirs:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._dirs.add(path.parent)
        tmp = path.with_name(f".{key}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
        try:
            with tmp.open("wb") as fh:
                np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        self.writes += 1
        return path
