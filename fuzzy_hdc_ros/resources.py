"""Locate this package's share files (config, ...) in any install layout.

Order: the ament index (colcon or a ROS install; pip installs of the wheel), then the source
tree next to the package (``pip install -e .`` installs no data_files).
"""

from __future__ import annotations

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
