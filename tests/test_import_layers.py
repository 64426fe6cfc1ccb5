"""The package's modules import one another in one-way layers: no circle, not even through a function-local
import (which only hides a circle until the function runs) or an import for type checking only (a circle in the
type graph: ``export`` types its model with a protocol rather than import ``prmorl``, which imports it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sb3_prmorl"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(tree: ast.AST) -> list[str]:
    """Every module an import statement names, anywhere in ``tree`` (``if TYPE_CHECKING:`` blocks included)."""
    found, pending = [], [tree]
    while pending:
        node = pending.pop()
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
        elif isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        pending.extend(ast.iter_child_nodes(node))
    return found


def import_graph() -> dict[str, set[str]]:
    """Each module of the package and the package modules it imports."""
    paths = {_module_name(path): path for path in PACKAGE.rglob("*.py")}
    return {
        name: {imported for imported in _imports(ast.parse(path.read_text())) if imported in paths} - {name}
        for name, path in paths.items()
    }


def find_circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules in order, the first repeated at the end), or ``None``."""
    state: dict[str, str] = {}
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = "open"
        path.append(module)
        for imported in sorted(graph[module]):
            if state.get(imported) == "open":
                return path[path.index(imported) :] + [imported]
            if imported not in state and (circle := visit(imported)):
                return circle
        state[module] = "done"
        path.pop()
        return None

    for module in sorted(graph):
        if module not in state and (circle := visit(module)):
            return circle
    return None


def test_the_package_has_no_import_circle() -> None:
    graph = import_graph()
    assert {"sb3_prmorl.prmorl", "sb3_prmorl.rollout", "sb3_prmorl.envs.registration"} <= graph.keys()
    circle = find_circle(graph)
    assert circle is None, "import circle: " + " -> ".join(circle or [])


@pytest.mark.parametrize(
    "code",
    [
        "def f():\n    from sb3_prmorl.a import x\n",
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from sb3_prmorl.a import x\n",
    ],
    ids=["function-local", "type-checking"],
)
def test_a_circle_through_a_hidden_import_is_found(code: str) -> None:
    graph = {"sb3_prmorl.b": set(), "sb3_prmorl.a": {"sb3_prmorl.b"}}
    graph["sb3_prmorl.b"] = {name for name in _imports(ast.parse(code)) if name in graph}
    assert find_circle(graph) == ["sb3_prmorl.a", "sb3_prmorl.b", "sb3_prmorl.a"]


def test_export_stands_below_prmorl() -> None:
    graph = import_graph()
    assert "sb3_prmorl.export" in graph["sb3_prmorl.prmorl"]
    assert "sb3_prmorl.prmorl" not in graph["sb3_prmorl.export"]


def test_the_restricted_unpickler_stands_at_the_ground() -> None:
    graph = import_graph()
    assert graph["sb3_prmorl.safe_pickle"] == set()
    users = {module for module, imported in graph.items() if "sb3_prmorl.safe_pickle" in imported}
    assert {"sb3_prmorl.data", "sb3_prmorl.policies", "sb3_prmorl.persistence"} <= users
