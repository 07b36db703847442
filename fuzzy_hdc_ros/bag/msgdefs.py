"""Message types by name, their ``ros2msg`` definitions and type hashes: wraps rosbags' typestore.

As rosbag2 (``LocalMessageDefinitionSource``), the definitions are those of the installed
interface files: each type's ``.msg`` is parsed by rosbags' parser into a typestore, whose
``generate_msgdef`` writes the type's definition, then every dependency once after a line of
80 ``=`` and ``MSG: pkg/Type``. Type hashes are those of the installed ``.json`` files, which
the publishers' type support announces (rosbags computes other hashes for types with ``char``
fields).
"""

from __future__ import annotations

import functools
import importlib
import json
import re
import sys
import threading
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.bag.errors import TypeNotFoundError

_TYPENAME = re.compile(r"^([a-zA-Z0-9_]+)/(?:(msg|srv|action)/)?([a-zA-Z0-9_]+)$")
_LOCK = threading.Lock()


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``(package, interface kind, Type)``; ``pkg/Type`` (old style) means ``pkg/msg/Type``."""
    m = _TYPENAME.match(type_name)
    if not m:
        raise TypeNotFoundError(f"not a ROS type name: {type_name!r} (expected pkg/msg/Type)")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalize_type_name(type_name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; full names are returned unchanged."""
    return "/".join(split_type_name(type_name))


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
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise TypeNotFoundError(f"message type {type_name} is not installed") from exc


def is_installed(type_name: str) -> bool:
    """True when :func:`import_type` succeeds."""
    try:
        import_type(type_name)
    except TypeNotFoundError:
        return False
    return True


def _interface_file(type_name: str, suffix: str) -> Path:
    """``share/<pkg>/<kind>/<Type><suffix>`` from the ament index; without
    ``AMENT_PREFIX_PATH``, from this Python environment (where the ROS wheels put it)."""
    from ament_index_python.packages import get_package_share_directory

    pkg, kind, name = split_type_name(type_name)
    try:
        share = Path(get_package_share_directory(pkg))
    except Exception as exc:  # unset index (OSError), unknown package (LookupError, ...)
        share = Path(sys.prefix) / "share" / pkg
        index = Path(sys.prefix) / "share" / "ament_index" / "resource_index" / "packages"
        if not (index / pkg).is_file():
            raise TypeNotFoundError(
                f"package {pkg} not found in the ament index (is AMENT_PREFIX_PATH set?)"
            ) from exc
    return share / kind / f"{name}{suffix}"


@functools.cache
def _store() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.EMPTY)


def _register(store: Any, type_name: str, depth: int = 0) -> None:
    """Add ``type_name`` and its dependencies from their installed ``.msg`` files."""
    from rosbags.interfaces import Nodetype
    from rosbags.typesys import get_types_from_msg

    if type_name in store.fielddefs:
        return
    if depth > 50:
        raise TypeNotFoundError(f"recursion too deep resolving the definition of {type_name}")
    path = _interface_file(type_name, ".msg")
    try:
        types = get_types_from_msg(path.read_text(encoding="utf-8"), type_name)
    except OSError as exc:
        raise TypeNotFoundError(f"no definition for {type_name} installed ({path})") from exc
    except Exception as exc:  # rosbags' parser refused it
        raise TypeNotFoundError(f"cannot parse the definition of {type_name}: {exc}") from exc
    store.register(types)
    for _name, (kind, param) in types[type_name][1]:
        while kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            kind, param = param[0]
        if kind == Nodetype.NAME:
            _register(store, param, depth + 1)


@functools.lru_cache(maxsize=256)
def message_definition(type_name: str) -> tuple[str, str]:
    """``(schema encoding, schema text)`` for a message type, as rosbag2 stores it:
    ``("ros2msg", text)``. TypeNotFoundError when the type is not installed."""
    from rosbags.typesys import TypesysError

    name = normalize_type_name(type_name)
    store = _store()
    with _LOCK:
        try:
            _register(store, name)
            return "ros2msg", store.generate_msgdef(name, ros_version=2)[0]
        except TypesysError as exc:
            raise TypeNotFoundError(f"no definition for {name} ({exc})") from exc


@functools.lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type description hash from the installed ``.json``; "" if absent."""
    name = normalize_type_name(type_name)
    try:
        data = json.loads(_interface_file(name, ".json").read_text(encoding="utf-8"))
    except (TypeNotFoundError, OSError, ValueError):
        return ""
    hashes = {e.get("type_name"): e.get("hash_string", "") for e in data.get("type_hashes", [])}
    return str(hashes.get(name, ""))
