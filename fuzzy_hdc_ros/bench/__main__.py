"""``make bench``: run every benchmark section and print one table.

``python -m fuzzy_hdc_ros.bench [SECTION ...]`` runs only the named sections, e.g.
``python -m fuzzy_hdc_ros.bench node`` the node benchmark alone.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: section -> module under fuzzy_hdc_ros.bench with ``run() -> list[dict]``
SECTIONS = {
    "dry_friction": "dry_friction",
    "hdc": "hdc",
    "extension": "extension",
    "node": "node",
    "flood": "flood",
    "bags": "bags",
    "start": "start",
    "sweep": "sweep",
    "multi": "multi",
}
#: what a plain ``make bench`` runs: every section
DEFAULT = list(SECTIONS)


def format_table(rows: list[dict]) -> str:
    cols = ["section", "benchmark", "value", "unit", "ratio"]
    cells = [[str(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(x[i]) for x in cells)) for i, c in enumerate(cols)]

    def line(xs: list[str]) -> str:
        return "| " + " | ".join(x.ljust(w) for x, w in zip(xs, widths, strict=True)) + " |"

    return "\n".join(
        [line(cols), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(x) for x in cells]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("sections", nargs="*", choices=[[], *SECTIONS], default=[])
    names = ap.parse_args(argv).sections or DEFAULT
    rows: list[dict] = []
    for name in names:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        mod = importlib.import_module(f"fuzzy_hdc_ros.bench.{SECTIONS[name]}")
        rows += [{"section": name, **r} for r in mod.run()]
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
