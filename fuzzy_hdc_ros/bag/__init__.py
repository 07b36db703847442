"""MCAP bags as rosbag2's MCAP storage plugin (Jazzy) writes them.

Modules: :mod:`.writer` (``BagWriter``), :mod:`.reader` (``BagReader``), :mod:`.msgdefs`
(message definitions and type hashes), :mod:`.qos` (``offered_qos_profiles``), :mod:`.cdr`
(a fast decoder of ``std_msgs/msg/Float64MultiArray``). Import them directly; this package
imports nothing heavy.
"""

from fuzzy_hdc_ros.bag.errors import (
    BagError,
    BagFormatError,
    BagWriteError,
    TypeNotFoundError,
)

__all__ = ["BagError", "BagFormatError", "BagWriteError", "TypeNotFoundError"]
