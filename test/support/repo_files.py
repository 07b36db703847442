"""The repository as the tests read it: its tracked files and the ``fuzzy-hdc`` command
lines of its docs."""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: how a doc's command line starts
PROGRAMS = ("fuzzy-hdc ", ".venv/bin/fuzzy-hdc ")


def tracked_files() -> list[str]:
    """The files git tracks (paths relative to the repository); skips outside a checkout."""
    import pytest

    try:
        out = subprocess.run(
            ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [f for f in out.splitlines() if (REPO / f).is_file()]


def doc_commands(text: str) -> list[list[str]]:
    """The arguments after ``fuzzy-hdc`` of each command line in a doc's ``text``
    (continuation lines joined, comments and a final ``&`` cut)."""
    out, joined = [], ""
    for raw in text.splitlines():
        line = raw.strip()
        if joined:
            line, joined = joined + " " + line, ""
        elif not line.startswith(PROGRAMS):
            continue
        if line.endswith("\\"):
            joined = line[:-1]
            continue
        words = shlex.split(line, comments=True)
        out.append(words[1:-1] if words[-1] == "&" else words[1:])
    return out
