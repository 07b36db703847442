"""Every module the package and its tests import is declared: package.xml (rosdep keys, or
listed as pip-only), setup.py's install_requires (the installed distributions that provide
the runtime imports are in its closure) and requirements*.txt (pins inside the ranges)."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[2]
#: runtime import -> package.xml key; None: no rosdep key (pip only, named in package.xml)
RUNTIME = {
    "rclpy": "rclpy",
    "rcl_interfaces": "rcl_interfaces",
    "builtin_interfaces": "builtin_interfaces",
    "std_msgs": "std_msgs",
    "sensor_msgs": "sensor_msgs",
    "diagnostic_msgs": "diagnostic_msgs",
    "std_srvs": "std_srvs",
    "rosgraph_msgs": "rosgraph_msgs",
    "lifecycle_msgs": "lifecycle_msgs",
    "ament_index_python": "ament_index_python",
    "numpy": "python3-numpy",
    "numba": "python3-numba",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "argcomplete": "python3-argcomplete",
    "scipy": "python3-scipy",
    "mcap": None,
    "rosbags": "python3-rosbags-pip",
    "zstandard": None,
    "lz4": None,
    "distributed": None,  # fuzzy-hdc sweep
    "dask": None,
    "pyarrow": None,
    "psutil": "python3-psutil",  # dask.distributed (and tools/bench/sweep.py)
    "launch": "launch",  # launch/*.launch.py, run by ros2 launch
    "launch_ros": "launch_ros",
}
#: imports of the tests only -> package.xml key
TEST_ONLY = {
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "mcap_ros2": "mcap-ros2-support",
    "packaging": "python3-packaging",
    "setuptools": "python3-setuptools",  # setup.py's packages (test_package_build.py)
    "cloudpickle": None,  # no rosdep key; installed with dask (pip)
}
#: the tests' own modules (test/**/*.py)
LOCAL_TEST_MODULES = {p.stem for p in (REPO / "test").rglob("*.py")}


def imports(paths: list[Path]) -> set[str]:
    """Top-level names of the absolute imports in these files, without the stdlib's."""
    found: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
            elif (  # pytest.importorskip("name")
                isinstance(node, ast.Call)
                and getattr(node.func, "attr", "") == "importorskip"
                and node.args
                and isinstance(node.args[0], ast.Constant)
            ):
                found.add(str(node.args[0].value).split(".")[0])
    return found - set(sys.stdlib_module_names) - {"fuzzy_hdc_ros", "__future__"}


def package_xml() -> dict[str, set[str]]:
    root = ET.parse(REPO / "package.xml").getroot()
    tags = ("exec_depend", "test_depend", "depend")
    return {t: {e.text.strip() for e in root.iter(t)} for t in tags}


def runtime_imports() -> set[str]:
    files = list((REPO / "fuzzy_hdc_ros").rglob("*.py")) + list((REPO / "launch").glob("*.py"))
    return imports(files)


def test_package_imports_are_exec_depends():
    deps = package_xml()
    exec_ = deps["exec_depend"] | deps["depend"]
    comment = (REPO / "package.xml").read_text()
    found = runtime_imports()
    unknown = found - set(RUNTIME)
    assert not unknown, f"add {sorted(unknown)} to package.xml and RUNTIME here"
    for module in found:
        key = RUNTIME[module]
        if key is None:
            assert re.search(rf"pip-only|from pip[\s\S]*\b{module}\b", comment), module
        else:
            assert key in exec_, f"package.xml lacks <exec_depend>{key}</exec_depend>"


def test_test_imports_are_test_or_exec_depends():
    """The tests' imports, and those of the repository's tools (tools/bench: run from the
    repository like the tests, not installed)."""
    deps = package_xml()
    files = list((REPO / "test").rglob("*.py")) + list((REPO / "tools").rglob("*.py"))
    found = imports(files) - LOCAL_TEST_MODULES - {"tools"}
    known = RUNTIME | TEST_ONLY
    unknown = found - set(known)
    assert not unknown, f"add {sorted(unknown)} to package.xml and TEST_ONLY here"
    declared = deps["exec_depend"] | deps["test_depend"] | deps["depend"]
    for module in found:
        if known[module] is not None:
            assert known[module] in declared, module


def _setup_requires() -> list[Requirement]:
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == (
            "INSTALL_REQUIRES"
        ):
            return [Requirement(s) for s in ast.literal_eval(node.value)]
    raise AssertionError("setup.py has no INSTALL_REQUIRES")


def _pins(name: str) -> dict[str, str]:
    out = {}
    for line in (REPO / name).read_text().splitlines():
        line = line.split("#")[0].strip()
        if line and not line.startswith("-r"):
            dist, _, ver = line.partition("==")
            out[canonicalize_name(dist)] = ver
    return out


def test_install_requires_match_requirements_txt():
    reqs = {canonicalize_name(r.name): r for r in _setup_requires()}
    pins = _pins("requirements.txt")
    assert set(reqs) == set(pins)
    for name, req in reqs.items():
        assert req.specifier, f"{name}: give a range"
        assert req.specifier.contains(pins[name]), (name, str(req.specifier), pins[name])


def _closure(names: set[str]) -> set[str]:
    seen: set[str] = set()
    todo = list(names)
    while todo:
        name = canonicalize_name(todo.pop())
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = metadata.requires(name) or []
        except metadata.PackageNotFoundError:
            continue
        for text in requires:
            req = Requirement(text)
            if req.marker is None or req.marker.evaluate({"extra": ""}):
                todo.append(req.name)
    return seen


def test_install_requires_provide_every_runtime_import():
    closure = _closure({r.name for r in _setup_requires()})
    providers = metadata.packages_distributions()
    for module in runtime_imports() - {"launch", "launch_ros"}:
        dists = {canonicalize_name(d) for d in providers.get(module, [])}
        if not dists:
            pytest.fail(f"{module} is imported but not installed here")
        assert dists & closure, f"{module} ({sorted(dists)}) is not pulled in by install_requires"
