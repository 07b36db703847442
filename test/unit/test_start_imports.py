"""What a start does not load: the node module imports rclpy and no numba (the rclpy node
exists before the solver imports, ``fuzzy_hdc_ros.node.node``), and building a model's
stepper loads no compiled code of the built-in choice rules (the kernel inlines them)."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.factory import make_stepper

PACKAGE = "fuzzy_hdc_ros"


def _module_level_imports(path: Path, name: str) -> set[str]:
    """The modules a module imports when it is imported: its import statements outside
    functions and outside ``if TYPE_CHECKING:`` (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()

    def visit(nodes: list[ast.stmt]) -> None:
        for node in nodes:
            if isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.rsplit(".", node.level - 1)[0]
                    base = f"{parent}.{base}" if base else parent
                out.add(base)
                out.update(f"{base}.{a.name}" for a in node.names)  # submodules
            elif isinstance(node, ast.If):
                test = node.test
                if not (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"):
                    visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try | ast.With):
                visit(node.body)
                for handler in getattr(node, "handlers", []):
                    visit(handler.body)

    visit(tree.body)
    return out


def _closure(root: str) -> set[str]:
    """Every module an import of ``root`` imports: the package's own modules followed
    through their module-level imports (with their parent packages), the others listed."""
    seen: set[str] = set()
    todo = [root]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if not name.startswith(PACKAGE):
            continue
        try:
            spec = importlib.util.find_spec(name)
        except ModuleNotFoundError:  # a name imported from a module, not a module
            continue
        if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
            continue
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        todo.extend(_module_level_imports(Path(spec.origin), name))
    return seen


def test_the_node_module_imports_rclpy_and_no_numba_nor_the_solver():
    imported = _closure("fuzzy_hdc_ros.node.node")
    assert "rclpy.node" in imported and "rclpy.lifecycle" in imported  # the walk sees imports
    assert not {m for m in imported if m.split(".")[0] in ("numba", "llvmlite", "numpy")}
    heavy = ("fuzzy_hdc_ros.solver", "fuzzy_hdc_ros.models", "fuzzy_hdc_ros.device")
    assert not {m for m in imported if m.startswith(heavy)}


def test_the_closure_follows_the_package_s_imports():
    """The walk itself: the runtime module reaches numba through the device and the solver."""
    imported = _closure("fuzzy_hdc_ros.node.runtime")
    assert "fuzzy_hdc_ros.device.device" in imported
    assert "fuzzy_hdc_ros.solver.integrate" in imported
    assert "numba" in imported


def test_a_stepper_of_each_model_loads_no_compiled_choice_rule():
    for name in registry.names():
        stepper = make_stepper(name, 3)
        stepper.advance_held(2, np.zeros(len(stepper.model.inputs)))
    rules = [r.func for r in map(choice.get, choice.names()) if r.code != choice.USER]
    assert len(rules) == 6
    assert all(not rule.overloads for rule in [*rules, choice.builtin_choose])
