"""The studio package's shape: no import cycles between its modules (the GUI never imports
the studio it drives) and the ROS mode built from the shared pieces, not copies."""

from __future__ import annotations

import ast
from pathlib import Path

STUDIO = Path(__file__).resolve().parents[2] / "studio"


def _module_name(path: Path) -> str:
    parts = path.relative_to(STUDIO.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """studio module -> the studio modules it imports (TYPE_CHECKING imports included)."""
    paths = {_module_name(p): p for p in STUDIO.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in paths.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps.add(node.module)
                deps.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d in paths and d not in (name, "studio")}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    found: list[list[str]] = []
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(u: str) -> None:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                found.append([*stack[stack.index(v) :], v])
            elif v not in state:
                visit(v)
        state[u] = 2
        stack.pop()

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def test_no_import_cycles_in_studio() -> None:
    graph = _imports()
    assert "studio.app" in graph and "studio.panels" in graph
    assert _cycles(graph) == []


def test_panels_do_not_import_the_studios() -> None:
    graph = _imports()
    for gui in ("studio.panels", "studio.ros.panels", "studio.param_controls"):
        assert not graph[gui] & {"studio.app", "studio.ros_app"}, gui


def test_ros_mode_shares_the_server_and_controls() -> None:
    graph = _imports()
    ros = set().union(*(deps for m, deps in graph.items() if m.startswith("studio.ros")))
    assert {"studio.server", "studio.param_controls", "studio.clients"} <= ros
    assert "studio.app" not in ros  # the ROS mode does not go through the simulator studio
