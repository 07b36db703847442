"""MCAP bags as rosbag2's MCAP storage plugin (Jazzy) writes them, read with checks.

The public names are below (``from fuzzy_hdc_ros.bag import BagReader``), each imported on
first use, so importing the package costs nothing. Each module's first line says whether it
wraps a library or does what none does:

- writing: :mod:`.writer` (mcap's ``Writer``), :mod:`.msgdefs` (rosbags' typestore),
  :mod:`.qos` (rosbags' QoS parser), :mod:`.metadata` (rosbag2's metadata, PyYAML),
  :mod:`.layout` (a file or a bag directory), :mod:`.rclpy_serialization` (the only rclpy use);
- reading with checks: :mod:`.reader` on :mod:`.catalog` (the summary or a scan),
  :mod:`.chunks` and :mod:`.mcapio` (mcap's record classes and ``StreamReader``),
  :mod:`.integrity` (what was checked);
- tools: :mod:`.reindex`, :mod:`.bands` (the figure and the text of ``info`` are drawn and
  printed outside this package: ``offline/plotting.py``, ``cli/info.py``).
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_WHERE = {
    "BagReader": "reader",
    "BagMessage": "reader",
    "ChunkView": "chunks",
    "Recovery": "catalog",
    "TopicInfo": "catalog",
    "Check": "integrity",
    "Integrity": "integrity",
    "BagWriter": "writer",
    "open_bag": "writer",
    "QosProfile": "qos",
    "BandData": "bands",
    "Bands": "bands",
    "load_bands": "bands",
    "reindex_bag": "reindex",
    "ReindexResult": "reindex",
    "BagError": "errors",
    "BagFormatError": "errors",
    "BagWriteError": "errors",
    "BagExistsError": "errors",
    "TypeNotFoundError": "errors",
    "BagDamageWarning": "errors",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
