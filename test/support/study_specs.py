"""The project's study specs (config/sweeps/*.yaml) as documents to shorten in tests."""

from pathlib import Path

import yaml

from fuzzy_hdc_ros.offline.sweep import spec

DIR = Path(__file__).resolve().parents[2] / "config" / "sweeps"
#: the study specs (each regenerates a docs table) and the spec of docs/SWEEPS.md's example
STUDIES = (
    "paper_measurements",
    "paper_conclusions",
    "paper_steps",
    "hdc_steps",
    "uncertainty_gap",
    "uncertainty_gap_quick",
)


def read(name: str) -> dict:
    """The spec's YAML document (to change before :func:`parse`)."""
    return yaml.safe_load((DIR / f"{name}.yaml").read_text())


def parse(doc: dict, name: str = "sweep") -> spec.Sweep:
    """A (changed) document parsed as if it were the file (params files found beside it)."""
    return spec.parse(doc, name, DIR)


def shortened(doc: dict, **over) -> dict:
    """``doc`` with ``over`` set in its base and in every case that sets the same key."""
    doc = {**doc, "base": {**(doc.get("base") or {}), **over}}
    if "cases" in doc:
        doc["cases"] = [{**c, **{k: v for k, v in over.items() if k in c}} for c in doc["cases"]]
    return doc
