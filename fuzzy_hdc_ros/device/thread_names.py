"""OS names for the project's threads, so that ``top -H``, ``ps -L`` and the benchmarks find
them (Python 3.11 names only its own thread objects)."""

from __future__ import annotations


def name_os_thread(name: str) -> None:
    """Give the calling thread the OS name ``name`` (at most 15 bytes: Linux
    ``prctl(PR_SET_NAME)``); nothing where that is not available."""
    import ctypes

    try:
        libc = ctypes.CDLL(None)  # the process's own symbols: libc's prctl on Linux
        libc.prctl(15, name.encode()[:15], 0, 0, 0)  # 15 = PR_SET_NAME
    except (OSError, AttributeError):
        pass
