"""Params files keyed ``/**`` apply under any namespace and node name: the reader's matching
rules (as rcl's) and which entries apply (the node under remaps, as a process:
test/integration/test_params_remap.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fuzzy_hdc_ros.device.params_file import matches, read_params_file
from fuzzy_hdc_ros.errors import InvalidInputError

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["dry_friction.yaml", "hdc.yaml"])
def test_shipped_params_files_are_keyed_for_every_node(name):
    doc = yaml.safe_load((REPO / "config" / name).read_text())
    assert list(doc) == ["/**"]


@pytest.mark.parametrize(
    ("key", "node", "expected"),
    [
        ("/**", "/fuzzy_hdc", True),
        ("/**", "/cyl/a/fuzzy_hdc", True),
        ("fuzzy_hdc", "fuzzy_hdc", True),
        ("fuzzy_hdc", "/cyl/fuzzy_hdc", False),  # relative keys are under /, as in rcl
        ("/cyl/fuzzy_hdc", "/cyl/fuzzy_hdc", True),
        ("/cyl/*", "/cyl/cyl1", True),
        ("/cyl/*", "/cyl/a/cyl1", False),
        ("/**/cyl1", "/cyl/a/cyl1", True),
        ("/**/cyl1", "/cyl1", True),
        ("/**/cyl1", "/cyl/cyl2", False),
        ("/cyl*", "/cyl1", True),
    ],
)
def test_node_name_matching(key, node, expected):
    assert matches(key, node) is expected


def test_entries_that_match_are_merged_in_file_order(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    model: dry_friction\n    mu: 0.3\n    a: 2.0\n"
        "/cyl/cyl1:\n  ros__parameters:\n    mu: 0.1\n"
        "other:\n  ros__parameters:\n    a: 5.0\n"
    )
    assert read_params_file(path, node="/cyl/cyl1").params == {"mu": 0.1, "a": 2.0}
    assert read_params_file(path, node="/cyl2").params == {"mu": 0.3, "a": 2.0}
    assert read_params_file(path, node="other").params == {"mu": 0.3, "a": 5.0}
    assert read_params_file(path).params == {"mu": 0.3, "a": 2.0}  # first entry
    only_a = tmp_path / "q.yaml"
    only_a.write_text("a:\n  ros__parameters:\n    mu: 1.0\n")
    with pytest.raises(InvalidInputError, match="no entry"):
        read_params_file(only_a, node="/b")


def test_params_file_arguments_and_entries_that_apply_to_no_node(tmp_path):
    from fuzzy_hdc_ros.device.params_file import params_files, unmatched

    argv = ["hdc_node", "--params-file", "not-ros.yaml", "--ros-args", "-p", "a:=1",
            "--params-file", "x.yaml", "-r", "__ns:=/c", "--", "--ros-args",
            "--params-file", "y.yaml"]  # fmt: skip
    assert params_files(argv) == ["x.yaml", "y.yaml"]
    named = tmp_path / "named.yaml"
    named.write_text("fuzzy_hdc:\n  ros__parameters:\n    alpha_levels: 5\n")
    assert unmatched(named, "/fuzzy_hdc") is None
    assert unmatched(named, "/cyl/fuzzy_hdc") == ["fuzzy_hdc"]  # a relative key is under /
    assert unmatched(REPO / "config" / "hdc.yaml", "/cyl/fuzzy_hdc") is None  # keyed /**
    assert unmatched(tmp_path / "missing.yaml", "/x") is None
