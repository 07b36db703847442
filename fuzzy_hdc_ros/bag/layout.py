"""Where a bag lives, one ``.mcap`` file or rosbag2's bag directory, which no library handles
as rosbag2 does (rosbags' writer names its file ``NAME.mcap`` and writes only directories).

``ros2 bag record -o NAME`` writes ``NAME/NAME_0.mcap`` and, when the recording is closed,
``NAME/metadata.yaml``; here a name ending in ``.mcap`` is one file instead. Readers take both:
a directory through its ``metadata.yaml`` or, without one (a killed recording), its only
``.mcap`` file.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.errors import BagError, BagExistsError, BagFormatError

METADATA_FILE = "metadata.yaml"
SUFFIX = ".mcap"


@dataclass(frozen=True)
class BagTarget:
    """Where a writer puts a bag: the file ``mcap`` and the bag ``directory`` (None: one file)."""

    mcap: Path
    directory: Path | None = None

    @property
    def metadata_path(self) -> Path | None:
        return None if self.directory is None else self.directory / METADATA_FILE

    @property
    def shown(self) -> Path:
        """The name a user gave: the directory, or the file."""
        return self.directory or self.mcap


def target(name: str | Path) -> BagTarget:
    """``run.mcap`` -> that file; ``run`` -> ``run/run_0.mcap`` in the bag directory ``run``."""
    path = Path(name)
    if path.name.endswith(SUFFIX):
        return BagTarget(path)
    if not path.name or path.name in (".", ".."):
        raise BagError(f"{name!r} is not a bag name (give a new directory name or FILE.mcap)")
    return BagTarget(path / f"{path.name}_0{SUFFIX}", path)


def _own_entry(directory: Path, entry: str) -> bool:
    """A file a bag directory of this name holds: metadata.yaml or NAME_<n>.mcap."""
    stem, number = f"{directory.name}_", entry[len(directory.name) + 1 : -len(SUFFIX)]
    own = entry.startswith(stem) and entry.endswith(SUFFIX) and number.isdigit()
    return entry == METADATA_FILE or own


def prepare(tgt: BagTarget, overwrite: bool) -> None:
    """Make the bag directory (nothing to do for a single file). An existing one is refused
    (:class:`BagExistsError`), as by ``ros2 bag record``; with ``overwrite`` it is emptied
    when it holds only a bag's files (``metadata.yaml``, ``NAME_<n>.mcap``), else refused."""
    d = tgt.directory
    if d is None:
        return
    if not (d.exists() or d.is_symlink()):
        try:
            d.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"cannot create bag directory {d}: {exc.strerror or exc}") from exc
        return
    if not overwrite:
        raise BagExistsError(f"bag directory {d} exists already; not overwriting it")
    if not d.is_dir():
        raise BagError(f"{d} exists and is not a directory; not overwriting it")
    entries = sorted(os.listdir(d))
    foreign = [e for e in entries if not _own_entry(d, e) or not (d / e).is_file()]
    if foreign:
        raise BagError(
            f"{d} holds files that are not this bag's ({', '.join(foreign[:3])}); "
            "not overwriting it"
        )
    for e in entries:
        (d / e).unlink()


def write_metadata_file(path: Path, node: dict[str, Any]) -> None:
    """Write ``metadata.yaml`` (via a temporary file and a rename: never half a file)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(md.dump({md.FILE_KEY: node}), encoding="utf-8")
    os.replace(tmp, path)


@dataclass(frozen=True)
class BagSource:
    """What a reader opens: the ``.mcap`` file, and for a bag directory the directory and its
    parsed ``metadata.yaml`` (None when it is missing)."""

    mcap: Path
    directory: Path | None = None
    metadata: dict[str, Any] | None = None


def looks_like_bag(name: str | Path) -> bool:
    """True for a ``.mcap`` name, or a directory holding ``metadata.yaml`` or a ``.mcap``."""
    path = Path(name)
    if path.name.endswith(SUFFIX) or not path.is_dir():
        return path.name.endswith(SUFFIX)
    return (path / METADATA_FILE).is_file() or any(path.glob(f"*{SUFFIX}"))


def source(path: str | Path) -> BagSource:
    """The bag at ``path`` (a ``.mcap`` file or a bag directory); BagError when a directory
    is not a readable MCAP bag (other storage, file compression, split files, no file)."""
    path = Path(path)
    meta_path = path / METADATA_FILE
    if not path.is_dir():
        return BagSource(path)
    if not meta_path.is_file():
        found = sorted(path.glob(f"*{SUFFIX}"))
        if len(found) != 1:
            what = "no .mcap file" if not found else f"{len(found)} .mcap files"
            raise BagError(f"{path}: no {METADATA_FILE} and {what}; give the .mcap file")
        warnings.warn(
            f"{path} has no {METADATA_FILE} (a recording that was not closed?); "
            f"reading {found[0].name}",
            stacklevel=3,
        )
        return BagSource(found[0], path)
    import yaml

    try:
        meta = md.parse(meta_path.read_text(encoding="utf-8", errors="replace"), md.FILE_KEY)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagFormatError(f"{meta_path}: not a rosbag2 metadata file ({reason})") from None
    files, mode = meta.get("relative_file_paths"), meta.get("compression_mode")
    if meta.get("storage_identifier") != "mcap":
        storage = meta.get("storage_identifier")
        raise BagFormatError(f"{path}: storage {storage!r}, not mcap; only MCAP bags are read")
    if str(mode or "").lower() not in ("", "none"):
        raise BagFormatError(
            f"{path}: compression_mode {mode!r} (files compressed as a whole) is not supported"
        )
    if not isinstance(files, list) or not files:
        raise BagFormatError(f"{meta_path}: relative_file_paths lists no file")
    if len(files) > 1:
        raise BagFormatError(
            f"{path}: a split bag ({len(files)} files) is not supported; give one .mcap file"
        )
    if not (path / str(files[0])).is_file():
        raise BagError(f"{path}: {files[0]} (named in {METADATA_FILE}) is missing")
    return BagSource(path / str(files[0]), path, meta)


def directory_size(path: Path) -> int:
    """Bytes of the regular files directly in ``path`` (rosbag2's bag size)."""
    return sum(e.stat().st_size for e in os.scandir(path) if e.is_file())
