"""The names of the compiled kernel copies (:func:`.kernel.kernel_for`), in plain Python.

numba keys a cached function by its own source file only; a kernel copy also compiles the
model's hooks and the solver's helpers into itself, so its name carries a hash of every file
it is compiled from: an edited model never loads a stale kernel. This module imports no
numba code, so that a start can ask whether the cache holds its kernel before anything
compiles (:func:`~.numba_internals.kernel_cached`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
from pathlib import Path
from typing import Any

_SOLVER = Path(__file__).resolve().parent
_PACKAGE = _SOLVER.parent
#: the file of the kernel's step loop (numba's cache index of every copy is kept beside it)
KERNEL_FILE = _SOLVER / "kernel.py"
#: the sources every kernel is compiled from besides the hooks' own files
SOURCES = (
    KERNEL_FILE,
    _SOLVER / "choice.py",
    _SOLVER / "signals.py",
    _SOLVER / "signatures.py",
    _SOLVER / "problem.py",
    _SOLVER / "numba_internals.py",
    _PACKAGE / "fuzzy" / "interval.py",
    _PACKAGE / "fuzzy" / "signum.py",
    _PACKAGE / "models" / "signatures.py",
)


def _py(func: Any) -> Any:
    return getattr(func, "py_func", func)


def _source(func: Any) -> Path | None:
    try:
        path = inspect.getsourcefile(_py(func))
    except TypeError:
        return None
    return Path(path).resolve() if path else None


def source_files(hooks: tuple[Any, ...]) -> list[Path] | None:
    """The files a kernel for ``hooks`` is compiled from (None: a hook has no source file;
    then the kernel is compiled without the disk cache)."""
    files = set(SOURCES)
    for hook in hooks:
        path = _source(hook)
        if path is None:
            return None
        files.add(path)
    return sorted(files)


def _clean(part: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in part)


def label(rhs: Any, choose: Any = None) -> str:
    """A readable part of a kernel's name: the rhs's module and name (and a user rule's)."""
    parts = [_py(rhs).__module__.rsplit(".", 1)[-1], _py(rhs).__name__]
    if choose is not None:
        parts.append(_py(choose).__name__)
    return "_".join(_clean(p) for p in parts)


def kernel_name(name_label: str, files: list[Path]) -> str:
    """The cached kernel's name: ``integrate_<label>_<hash of the files' contents>``."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return f"integrate_{name_label}_{digest.hexdigest()[:16]}"


def model_kernel_name(module: str) -> str | None:
    """The name of the kernel of a packaged model's built-in rules, found without importing
    the model: its hooks are ``rhs`` of ``module`` and hooks of ``module`` or of
    ``models/signatures.py`` (None when the module is not found)."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        return None
    files = sorted({*SOURCES, Path(spec.origin).resolve()})
    return kernel_name(f"{_clean(module.rsplit('.', 1)[-1])}_rhs", files)
