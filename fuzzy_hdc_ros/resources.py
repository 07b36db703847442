"""Locate this package's share files (config, launch, layouts) in any install layout.

Order: the ament index (colcon or a ROS install; pip installs of the wheel), then the source
tree next to the package (``pip install -e .`` installs no data_files).
:func:`default_ament_prefix` lets the entry points find the message definitions of a
venv install (the PyPI ROS wheels put them under ``sys.prefix``) without a sourced setup file.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "fuzzy_hdc_ros"


def share_dir() -> Path:
    """The package's share directory, or the source checkout when it is not installed."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            path = Path(get_package_share_directory(PACKAGE))
            if (path / "config").is_dir():
                return path
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parent.parent


def share_file(relative: str) -> Path:
    """Path of a share file such as ``config/hdc.yaml``; FileNotFoundError if absent."""
    path = share_dir() / relative
    if not path.exists():
        raise FileNotFoundError(f"package file not found: {relative} (looked in {path.parent})")
    return path


def default_ament_prefix() -> None:
    """Set ``AMENT_PREFIX_PATH`` to this environment's prefix (``sys.prefix``) when it is
    unset or empty, as a sourced ROS setup file would; a value already set is kept.

    Without it a venv install finds no rmw implementation or message definitions (the
    recorder fails with ``no definition for std_msgs/msg/Float64MultiArray installed``).
    Call it first in an entry point, before rclpy or ament_index_python are used.
    """
    if not os.environ.get("AMENT_PREFIX_PATH"):
        os.environ["AMENT_PREFIX_PATH"] = sys.prefix
