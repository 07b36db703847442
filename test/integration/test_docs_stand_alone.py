"""The repository stands alone: no file names a path outside it."""

import re
from pathlib import Path

from repo_files import tracked_files

ROOT = Path(__file__).resolve().parents[2]
#: an absolute path of this machine, or a relative step out of the repository
OUTSIDE = re.compile(r"/work/|\.\./shared|(?<![\w.])\.\./\.\.")


def test_no_file_names_a_path_outside_the_repo():
    hits = []
    for name in tracked_files():
        path = ROOT / name
        if path.suffix not in {".py", ".md", ".yaml", ".yml", ".cfg", ".toml", ".txt", ".xml", ""}:
            continue
        if not path.is_file():
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if OUTSIDE.search(line) and name != "test/integration/test_docs_stand_alone.py":
                hits.append(f"{name}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
