"""The layer rule of ``planner/`` (see ``planner/__init__.py``), checked on the source.

Lower layers never import higher ones, packages of one layer do not import each other, no
module imports itself back through others (no cycles, deferred imports included), and nothing
in the core imports ``studio``, viser, matplotlib or a ROS client library.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PLANNER = ROOT / "planner"

#: package (first component below ``planner``) -> layer; a lower number is a lower layer.
LAYERS: dict[str, int] = {
    "": 0,  # planner/__init__.py
    "errors": 0,
    "fileio": 0,
    "types": 0,
    "kernels": -1,  # the kernel registry, below everything that declares kernels
    "config": 1,
    "world": 2,
    "planning": 3,
    "control": 3,
    "navigation": 4,
    "sim": 5,
    "tuning": 6,
    "bag": 6,
    "bench": 6,
    "ros1": 7,
    "cli": 8,
}
FOREIGN = ("studio", "viser", "matplotlib", "rospy", "rosgraph", "roslaunch", "rosbag")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at module level or inside functions."""
    tree = ast.parse(path.read_text(), filename=str(path))
    me = _module_name(path)
    pkg = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            # ``from planner.x import y`` may name a submodule y
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


MODULES = {_module_name(p): p for p in sorted(PLANNER.rglob("*.py"))}


def _resolve(name: str) -> str | None:
    """The planner module ``name`` refers to (itself or the package holding the attribute)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


GRAPH: dict[str, set[str]] = {}
for _name, _path in MODULES.items():
    _deps = {_resolve(m) for m in _imports(_path) if m == "planner" or m.startswith("planner.")}
    GRAPH[_name] = {d for d in _deps if d is not None and d != _name}


def test_every_package_has_a_layer() -> None:
    assert {_package(m) for m in MODULES} <= set(LAYERS)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_lower_layers_never_import_higher_ones(module: str) -> None:
    mine = _package(module)
    bad = []
    for dep in sorted(GRAPH[module]):
        theirs = _package(dep)
        if theirs == mine or dep == "planner":
            continue
        if LAYERS[theirs] >= LAYERS[mine]:
            bad.append(f"{dep} (layer {LAYERS[theirs]})")
    assert not bad, f"{module} (layer {LAYERS[mine]}) imports {bad}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_core_imports_no_ui_or_ros_client(module: str) -> None:
    found = {m for m in _imports(MODULES[module]) if m.split(".")[0] in FOREIGN}
    if _package(module) == "ros1":  # the ROS adapters may use rospy, never the UI
        found = {m for m in found if m.split(".")[0] in ("studio", "viser", "matplotlib")}
    assert not found, f"{module} imports {sorted(found)}"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles() -> None:
    assert not _cycles(GRAPH)


def test_the_checks_see_real_imports() -> None:
    # The rules above are only worth something if the graph is real and cycles are found.
    assert "planner.world.grid" in GRAPH["planner.planning.global_planner"]
    assert "planner.config.params" in GRAPH["planner.sim.simulator"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.slow
def test_planner_imports_without_viser() -> None:
    names = ", ".join(m for m in MODULES if _package(m) != "ros1")
    code = (
        f"import sys, {names}\n"
        "bad = [m for m in ('viser', 'studio', 'matplotlib', 'rospy') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
