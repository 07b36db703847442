"""MCAP bags as rosbag2's MCAP storage plugin (Jazzy) writes them, read with checks.

The public names are below (``from fuzzy_hdc_ros.bag import BagReader``); each is imported
on first use, so importing the package costs nothing. Modules:

- reading: :mod:`.reader` (``BagReader``) on :mod:`.summary` (the summary section),
  :mod:`.scan` (a bag without one), :mod:`.catalog` (topics, counts, chunk places) and
  :mod:`.chunks` (one checked chunk); :mod:`.integrity` (what was checked),
  :mod:`.reindex` (a finalized copy of a damaged bag), :mod:`.info` (``ros2 bag info``
  text), :mod:`.bands` and :mod:`.plotting` (alpha-level bands);
- writing: :mod:`.writer` (``BagWriter``: the rosbag2 meaning; ``open_bag``: a file or a
  bag directory, :mod:`.layout`) on :mod:`.sink` (the MCAP file), :mod:`.framing` and
  :mod:`.mcap_internals` (the batched path);
- rosbag2 pieces: :mod:`.msgdefs` (definitions, type hashes), :mod:`.qos`, :mod:`.metadata`;
- :mod:`.mcapio` (checked reads on top of mcap's reader), :mod:`.rclpy_serialization` (the
  only rclpy use), :mod:`.errors`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it
_WHERE = {
    "BagReader": "reader",
    "BagMessage": "reader",
    "ChunkView": "chunks",
    "Recovery": "scan",
    "TopicInfo": "catalog",
    "is_service_event": "catalog",
    "Check": "integrity",
    "Integrity": "integrity",
    "BagWriter": "writer",
    "open_bag": "writer",
    "QosProfile": "qos",
    "format_info": "info",
    "BandData": "bands",
    "Bands": "bands",
    "load_bands": "bands",
    "plot_bands": "plotting",
    "reindex_bag": "reindex",
    "ReindexResult": "reindex",
    "BagError": "errors",
    "BagFormatError": "errors",
    "BagWriteError": "errors",
    "BagExistsError": "errors",
    "TypeNotFoundError": "errors",
    "BagDamageWarning": "errors",
}

__all__ = [
    "BagDamageWarning",
    "BagError",
    "BagExistsError",
    "BagFormatError",
    "BagMessage",
    "BagReader",
    "BagWriteError",
    "BagWriter",
    "BandData",
    "Bands",
    "Check",
    "ChunkView",
    "Integrity",
    "QosProfile",
    "Recovery",
    "ReindexResult",
    "TopicInfo",
    "TypeNotFoundError",
    "format_info",
    "is_service_event",
    "load_bands",
    "open_bag",
    "plot_bands",
    "reindex_bag",
]

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.bands import BandData, Bands, load_bands
    from fuzzy_hdc_ros.bag.catalog import TopicInfo, is_service_event
    from fuzzy_hdc_ros.bag.chunks import ChunkView
    from fuzzy_hdc_ros.bag.errors import (
        BagDamageWarning,
        BagError,
        BagExistsError,
        BagFormatError,
        BagWriteError,
        TypeNotFoundError,
    )
    from fuzzy_hdc_ros.bag.info import format_info
    from fuzzy_hdc_ros.bag.integrity import Check, Integrity
    from fuzzy_hdc_ros.bag.plotting import plot_bands
    from fuzzy_hdc_ros.bag.qos import QosProfile
    from fuzzy_hdc_ros.bag.reader import BagMessage, BagReader
    from fuzzy_hdc_ros.bag.reindex import ReindexResult, reindex_bag
    from fuzzy_hdc_ros.bag.scan import Recovery
    from fuzzy_hdc_ros.bag.writer import BagWriter, open_bag


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
