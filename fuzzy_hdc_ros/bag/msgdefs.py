"""Message types: import by name, ``ros2msg`` definitions and RIHS01 type hashes.

The definition text follows rosbag2_cpp's ``LocalMessageDefinitionSource``: the root ``.msg``
text, then for every dependency (found with the same regular expression, sorted like its
``std::set``, depth first, each once) a line of 80 ``=``, a line ``MSG: pkg/Type`` and that
type's text. Types without a ``.msg`` fall back to ``.idl`` (``ros2idl`` encoding).
"""

from __future__ import annotations

import functools
import importlib
import json
import re
import sys
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.bag.errors import TypeNotFoundError

DELIMITER = "=" * 80 + "\n"
_TYPENAME = re.compile(r"^([a-zA-Z0-9_]+)/(?:(msg|srv|action)/)?([a-zA-Z0-9_]+)$")
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16"}
    | {"int32", "uint32", "int64", "uint64", "string"}
)


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``(package, interface kind, Type)``; ``pkg/Type`` (old style) means ``pkg/msg/Type``."""
    m = _TYPENAME.match(type_name)
    if not m:
        raise TypeNotFoundError(f"not a ROS type name: {type_name!r} (expected pkg/msg/Type)")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalize_type_name(type_name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; full names are returned unchanged."""
    pkg, kind, name = split_type_name(type_name)
    return f"{pkg}/{kind}/{name}"


def type_name_of(msg_or_class: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] not in ("msg", "srv", "action"):
        raise TypeNotFoundError(f"{cls!r} is not a generated ROS message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


@functools.lru_cache(maxsize=256)
def import_type(type_name: str) -> type:
    """The rclpy message class for a type name; TypeNotFoundError when not installed."""
    pkg, kind, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        cls = getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise TypeNotFoundError(f"message type {type_name} is not installed") from exc
    return cls


def is_installed(type_name: str) -> bool:
    """True when :func:`import_type` succeeds."""
    try:
        import_type(type_name)
    except TypeNotFoundError:
        return False
    return True


def _share_dir(package: str) -> Path:
    """The package's share directory from the ament index; when ``AMENT_PREFIX_PATH`` is not
    set, the index of this Python environment (where the PyPI ROS wheels install it)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except OSError as exc:  # AMENT_PREFIX_PATH unset or empty
        share = Path(sys.prefix) / "share"
        if (share / "ament_index" / "resource_index" / "packages" / package).is_file():
            return share / package
        raise TypeNotFoundError(
            f"package {package} not found in the ament index (is AMENT_PREFIX_PATH set?)"
        ) from exc
    except (PackageNotFoundError, LookupError, ValueError) as exc:
        raise TypeNotFoundError(
            f"package {package} not found in the ament index (is AMENT_PREFIX_PATH set?)"
        ) from exc


@functools.lru_cache(maxsize=512)
def _load(type_name: str, ext: str) -> tuple[str, tuple[str, ...]]:
    """Text and sorted dependencies of one definition file (``.msg`` or ``.idl``)."""
    pkg, kind, name = split_type_name(type_name)
    path = _share_dir(pkg) / ("srv" if kind == "srv" else "msg") / f"{name}{ext}"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TypeNotFoundError(f"no {ext} definition for {type_name} ({path})") from exc
    deps: set[str] = set()
    if ext == ".msg":
        for m in _MSG_FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t in _PRIMITIVES:
                continue
            deps.add(t if "/" in t else f"{pkg}/{t}")
    else:
        deps.update(m.group(1) for m in _IDL_INCLUDE.finditer(text))
    return text, tuple(sorted(deps))


def _full_text(root: str, ext: str, label: str) -> str:
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise TypeNotFoundError(f"recursion too deep resolving the definition of {root}")
        text, deps = _load(type_name, ext)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append("\n" + DELIMITER + f"{label}: {dep}\n" + append(dep, depth - 1))
        return "".join(parts)

    return append(root, 50)


@functools.lru_cache(maxsize=256)
def message_definition(type_name: str) -> tuple[str, str]:
    """``(schema encoding, schema text)`` for a message type, as rosbag2 stores it.

    ``("ros2msg", text)`` from ``.msg`` files; ``("ros2idl", text)`` when only ``.idl``
    exists. TypeNotFoundError when the package or its definitions are not installed.
    """
    split_type_name(type_name)
    try:
        return "ros2msg", _full_text(type_name, ".msg", "MSG")
    except TypeNotFoundError:
        try:
            idl = _full_text(type_name, ".idl", "IDL")
        except TypeNotFoundError as exc:
            raise TypeNotFoundError(f"no definition for {type_name} installed") from exc
        return "ros2idl", DELIMITER + f"IDL: {type_name}\n" + idl


@functools.lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type description hash from the installed ``.json``; "" if absent."""
    pkg, kind, name = split_type_name(type_name)
    try:
        path = _share_dir(pkg) / kind / f"{name}.json"
        data = json.loads(path.read_text(encoding="utf-8"))
    except (TypeNotFoundError, OSError, ValueError):
        return ""
    full = f"{pkg}/{kind}/{name}"
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""
