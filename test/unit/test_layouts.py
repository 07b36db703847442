"""The shipped Foxglove and PlotJuggler layouts name topics the node publishes and array
indices that hold the cuts their labels say (INTERFACE.md: index 2k lower, 2k+1 upper of
level r_k = k/(K-1)), for the default K."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.interface.cdr import bounds_layout
from fuzzy_hdc_ros.models import registry

REPO = Path(__file__).resolve().parents[2]
FOXGLOVE = REPO / "config" / "foxglove" / "hdc_layout.json"
PLOTJUGGLER = REPO / "config" / "plotjuggler" / "hdc_layout.xml"
MODEL = registry.get("hdc")
K = next(s.default for s in all_specs(MODEL) if s.name == "alpha_levels")
BOUNDS = set(topics.bounds_topics(MODEL.state_names))
SCALARS = {topics.APPLIED_VALVE_VOLTAGE, topics.VALVE_VOLTAGE}


def cut_of(index: int) -> tuple[float, str]:
    """(level, lower|upper) of a data index, from the layout the node publishes."""
    (_, size_k, _), (_, size_b, stride_b) = bounds_layout(K)
    assert size_b == 2 and 0 <= index < size_k * stride_b
    k, b = divmod(index, stride_b)
    return float(alpha_levels(K)[k]), ("lower", "upper")[b]


def test_the_published_levels_are_k_over_k_minus_1():
    assert np.allclose(alpha_levels(K), np.arange(K) / (K - 1), rtol=0, atol=1e-15)


def _panels(tree, out):
    if isinstance(tree, str):
        out.append(tree)
    else:
        _panels(tree["first"], out)
        _panels(tree["second"], out)
    return out


def test_foxglove_layout():
    doc = json.loads(FOXGLOVE.read_text())
    config = doc["configById"]
    assert sorted(_panels(doc["layout"], [])) == sorted(config)  # every panel is placed
    kinds = {pid.split("!")[0] for pid in config}
    assert {"Plot", "DiagnosticSummary", "DiagnosticStatusPanel"} <= kinds
    seen_bounds, seen_scalars = set(), set()
    for pid, panel in config.items():
        if pid.startswith("Diagnostic"):
            assert panel["topicToRender"] == topics.DIAGNOSTICS
        if not pid.startswith("Plot!"):
            continue
        for path in panel["paths"]:
            m = re.fullmatch(r"/(\w+)\.data(?:\[(\d+)\])?", path["value"])
            assert m, path["value"]
            topic, index = m.group(1), m.group(2)
            if index is None:
                assert topic in SCALARS, topic
                seen_scalars.add(topic)
                continue
            assert topic in BOUNDS, topic
            seen_bounds.add(topic)
            level, side = cut_of(int(index))
            label = path["label"]
            assert side in label.split(), label
            name = {0.0: "support", 1.0: "core"}.get(level, f"r={level:g}")
            assert label.startswith(name), (label, level)
            if level in (0.0, 1.0):
                assert f"(r={level:g})" in label
    assert seen_bounds == BOUNDS and seen_scalars == SCALARS


def test_plotjuggler_layout():
    root = ET.parse(PLOTJUGGLER).getroot()
    curves = [c.get("name") for c in root.iter("curve")]
    assert curves
    indices: dict[str, set[int]] = {}
    for name in curves:
        m = re.fullmatch(r"/(\w+)/data(?:\[(\d+)\])?", name)
        assert m, name
        if m.group(2) is None:
            assert m.group(1) in SCALARS
        else:
            assert m.group(1) in BOUNDS
            indices.setdefault(m.group(1), set()).add(int(m.group(2)))
    for topic, idx in indices.items():  # support, r = 0.5 and core, both bounds
        assert {cut_of(i) for i in idx} == {
            (r, s) for r in (0.0, 0.5, 1.0) for s in ("lower", "upper")
        }, topic
    selected = {t.get("name").lstrip("/") for t in root.iter("topic")}
    assert selected >= BOUNDS and selected <= BOUNDS | SCALARS | {topics.DIAGNOSTICS.lstrip("/")}


@pytest.mark.parametrize("path", [FOXGLOVE, PLOTJUGGLER])
def test_layouts_are_found_through_the_package_share(path):
    from fuzzy_hdc_ros.resources import share_file

    assert share_file(str(path.relative_to(REPO))).read_bytes() == path.read_bytes()
