"""The docs stay reference: no dated narrative, no measured figures outside the benchmark page
(docs link to its rows instead, and every link names a row the page has), and the page is
the generated one (every workload's table, its targets judged as the registry judges them).

The convention: speed, latency, late-tick and start-up figures live only in
docs/BENCHMARKS.md, written by ``make bench``; other docs name a row by its id
(``BENCHMARKS.md#node.off.cpu_tick``) and quote no such figure. Study tables that a
documented command prints about the model's behaviour stay in the docs.
"""

from __future__ import annotations

import re
from pathlib import Path

from tools.bench import page
from tools.bench.registry import WORKLOADS, Target

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "docs" / "BENCHMARKS.md"
#: changelog-like files, where dates belong
DATED = re.compile(r"(^|/)(CHANGELOG|CHANGES|NEWS|HISTORY)[^/]*$", re.I)
DATE = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")
#: phrases of a measurement's story rather than the product's reference
NARRATIVE = [
    r"\bidle machine\b",
    r"\bthis machine\b",
    r"\bthe machine today\b",
    r"\btoday\b",
    r"\bthis session\b",
    r"\b\d{1,2}:\d\d UTC\b",
    r"\bload (?:average )?(?:of )?(?:about )?\d",
    r"\bthrowaway\b",
    r"\bgit worktree\b",
    r"\bnot kept\)",
    r"\bmy own\b",
]
#: figures of speed and time measured on a machine (the page's units are added to these)
FIGURES = [
    r"\d\s*(?:k|M|G)?\s*(?:sample-)?(?:steps|messages|msg|scenarios|ticks|calls|trajectories)"
    r"\s*/\s*(?:s|CPU s)\b",
    r"\d\s*(?:µs|us)\b",
    r"\d\s*ms\s+(?:per|of)\s+(?:tick|call|message|step|scenario|CPU)\b",
    r"\breal-time factor (?:of |is |at )?\d",
    r"\d\s*% late\b",
    r"\blate ticks? (?:of |at |were |was |is )?\d",
    r"\d\s*(?:x|times) (?:faster|slower|sequential|as fast)\b",
    r"\b(?:took|takes about) \d[\d.]* ?(?:s|ms|min|minutes|seconds)\b",
]


def _sources() -> list[str]:
    """The repository's text files (its folders and top-level files; no build output)."""
    out = [p.name for p in ROOT.iterdir() if p.is_file() and not p.name.startswith(".")]
    for folder in ("docs", "fuzzy_hdc_ros", "tools", "test", "config", "launch"):
        out += [str(p.relative_to(ROOT)) for p in (ROOT / folder).rglob("*") if p.is_file()]
    return sorted(f for f in out if "__pycache__" not in f)


def _docs() -> list[str]:
    docs = ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]
    return [d for d in docs if d != "docs/BENCHMARKS.md"]


def _hits(patterns: list[str], docs: list[str]) -> list[str]:
    rx = re.compile("|".join(f"(?:{p})" for p in patterns), re.I)
    out = []
    for doc in docs:
        for n, line in enumerate((ROOT / doc).read_text().splitlines(), 1):
            if m := rx.search(line):
                out.append(f"{doc}:{n}: {m.group(0)!r} in: {line.strip()}")
    return out


def _page_units() -> list[str]:
    """The compound units of the page's rows (``M steps/s``, ``us per tick``, ...): a number
    before one of them in a doc is a figure the page may contradict."""
    units = {cells[2] for cells in page.row_cells(BENCHMARKS.read_text()).values()}
    return sorted(u for u in units if "/" in u or " per " in u)


def test_no_file_carries_a_date_outside_the_benchmark_page():
    hits = []
    for name in _sources():
        if name in {"docs/BENCHMARKS.md", "test/unit/test_docs_reference.py"}:
            continue
        if DATED.search(name):
            continue
        if Path(name).suffix not in {".md", ".py", ".yaml", ".yml", ".cfg", ".toml", ".txt"}:
            continue
        for n, line in enumerate((ROOT / name).read_text(errors="replace").splitlines(), 1):
            if DATE.search(line):
                hits.append(f"{name}:{n}: {line.strip()}")
    assert not hits, "dates belong in docs/BENCHMARKS.md:\n" + "\n".join(hits)


def test_the_docs_tell_no_story_of_a_measurement():
    hits = _hits(NARRATIVE, _docs())
    assert not hits, "dated or machine-bound narrative:\n" + "\n".join(hits)


def test_the_docs_quote_no_measured_figure():
    patterns = FIGURES + [rf"\d\s*{re.escape(u)}(?!\w)" for u in _page_units()]
    hits = _hits(patterns, _docs())
    assert not hits, "figures belong in docs/BENCHMARKS.md (link its rows):\n" + "\n".join(hits)


def test_the_patterns_catch_what_they_are_for():
    """The checks above fail on the kinds of sentence they exist to keep out."""
    assert _matches(FIGURES, "the bag writer is 284 000 msg/s in README")
    assert _matches(FIGURES, "the cylinder at K = 11 is 1.50 M steps/s")
    assert _matches(FIGURES, "about 0.43 ms of process CPU, 423 µs per tick")
    assert _matches(FIGURES, "late ticks 2.90, 2.76 and 16.8 %")
    assert _matches(NARRATIVE, "on the idle machine (2026-12-15 13:21 UTC, load 0.5)")
    assert _matches(NARRATIVE, "a git worktree of 6d27674, not kept)")
    assert DATE.search("until 2026-12-22: 4 blocks")
    assert not _matches(FIGURES + NARRATIVE, "dt = 1e-5 s, rate_hz 1000, K = 11, 1 kHz")


def _matches(patterns: list[str], text: str) -> bool:
    return any(re.search(p, text, re.I) for p in patterns)


def test_every_link_to_the_benchmark_page_names_one_of_its_rows():
    ids = set(page.row_cells(BENCHMARKS.read_text()))
    links = []
    for doc in ["README.md", *(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]:
        links += [
            (doc, m) for m in re.findall(r"BENCHMARKS\.md#([\w.-]+)", (ROOT / doc).read_text())
        ]
    assert len(links) >= 10  # the docs do link to it
    missing = [f"{doc}: #{rid}" for doc, rid in links if rid not in ids]
    assert not missing, "links to rows the page does not have:\n" + "\n".join(missing)


def test_every_row_a_doc_names_is_on_the_benchmark_page():
    """A row id in backticks (``node.off.cpu_tick``, of a workload the page has) names a
    row the page has, as a link does."""
    ids = set(page.row_cells(BENCHMARKS.read_text()))
    workloads = {rid.split(".", 1)[0] for rid in ids}
    named = re.compile(r"`([a-z][\w]*(?:\.[\w*]+)+)`")
    missing = []
    for doc in _docs():
        for rid in named.findall((ROOT / doc).read_text()):
            if rid.split(".", 1)[0] not in workloads or "*" in rid or rid in ids:
                continue
            if not re.search(r"\.(py|yaml|md|mcap|png)$", rid):  # not a file's name
                missing.append(f"{doc}: `{rid}`")
    assert not missing, "rows the page does not have:\n" + "\n".join(missing)


def test_the_benchmark_commands_the_docs_give_exist():
    modules = {p.stem for p in (ROOT / "tools" / "bench").glob("*.py")}
    bad = []
    for doc in ["README.md", *(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]:
        text = (ROOT / doc).read_text()
        bad += [f"{doc}: tools.bench.{m}" for m in re.findall(r"tools\.bench\.(\w+)", text)
                if m not in modules]  # fmt: skip
        bad += [f"{doc}: WORKLOAD={w}" for w in re.findall(r"WORKLOAD=(\w+)", text)
                if w not in WORKLOADS and w != "NAME"]  # fmt: skip
        if "fuzzy_hdc_ros.bench" in text:
            bad.append(f"{doc}: fuzzy_hdc_ros.bench (now tools/bench, not installed)")
    assert not bad, "\n".join(bad)


def _target(text: str) -> Target:
    op, bound, issue = re.fullmatch(r"(>=|<=|==) (\S+) \(#(\d+)\)", text).groups()
    try:
        return Target(op, float(bound), int(issue))
    except ValueError:
        return Target(op, bound, int(issue))


def test_the_benchmark_page_is_the_generated_one():
    text = BENCHMARKS.read_text()
    assert page.machine_block(text), "the page describes no machine"
    blocks = page.blocks(text)
    assert list(blocks) == list(WORKLOADS), "a table per workload, in the registry's order"
    seen: set[str] = set()
    for name, body in blocks.items():
        cells = page.row_cells(body)
        assert cells or "Not run yet" in body, name
        for rid, (_what, value, _unit, target, met, command) in cells.items():
            assert rid.startswith(f"{name}.") and rid not in seen, rid
            seen.add(rid)
            assert command.startswith("`") and command.endswith("`"), rid
            if target:
                try:
                    v: float | str = float(value)
                except ValueError:
                    v = value
                goal = _target(target)
                if v == goal.bound:  # rounded onto the bound: the page judged the exact value
                    continue
                want = goal.met(v)
                assert met == {True: "yes", False: "**no**", None: "n/a"}[want], rid
    summary = text.split("## Targets", 1)[1].split("\n## ", 1)[0]
    with_target = [r for r, c in page.row_cells(text).items() if c[3]]
    assert all(f"[`{r}`](#{r})" in summary for r in with_target)


def test_the_readme_starts_with_the_two_command_quick_start_ci_runs():
    """README.md's first code block is exactly ``make demo`` and ``make test``, and CI
    (``.ci/run``) runs that same ``make test``."""
    text = (ROOT / "README.md").read_text()
    block = text.split("```", 2)[1]
    commands = [ln.split("#")[0].strip() for ln in block.splitlines()[1:] if ln.strip()]
    assert commands == ["make demo", "make test"], commands
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert "make test" in ci
