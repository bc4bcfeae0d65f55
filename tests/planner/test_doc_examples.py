"""The ``Example::`` blocks of the docstrings run.

Every module, class and function docstring in ``planner/`` and ``studio/`` whose example is
introduced by ``Example::`` is executed in its module's namespace, with a few names an
example may assume without defining them (:func:`context`: the house map and scenario, a
plan on it, a pose, a scan). An example that needs a server, a ROS graph or files of its own
says so with ``Example (not run)::`` and is only compiled.
"""

from __future__ import annotations

import ast
import importlib
import math
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
HOUSE = ROOT / "maps" / "scenarios" / "house.yaml"
RUN = "Example::"
COMPILE_ONLY = "Example (not run)::"
#: modules whose example takes seconds (it records a whole run)
SLOW = {"planner.bag.record"}


def _blocks(doc: str) -> Iterator[tuple[str, bool]]:
    """(code, run) for each example block of a docstring."""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        head = line.strip()
        if head not in (RUN, COMPILE_ONLY):
            continue
        indent = len(line) - len(line.lstrip())
        body: list[str] = []
        for nxt in lines[i + 1 :]:
            if nxt.strip() and len(nxt) - len(nxt.lstrip()) <= indent:
                break
            body.append(nxt)
        yield textwrap.dedent("\n".join(body)).strip("\n"), head == RUN


def _examples() -> Iterator[Any]:
    for pkg in ("planner", "studio"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            module = ".".join(parts)
            tree = ast.parse(path.read_text())
            nodes: list[Any] = [tree] + [
                n
                for n in ast.walk(tree)
                if isinstance(n, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            ]
            for node in nodes:
                doc = ast.get_docstring(node)
                if not doc:
                    continue
                where = getattr(node, "name", "<module>")
                for k, (code, run) in enumerate(_blocks(doc)):
                    marks = (pytest.mark.slow,) if module in SLOW else ()
                    yield pytest.param(module, code, run, id=f"{module}:{where}:{k}", marks=marks)


EXAMPLES = list(_examples())


def context() -> dict[str, Any]:
    """Names the examples may use without defining them."""
    from planner.config.params import default_params
    from planner.navigation.setup import build_costmap, planner_options
    from planner.planning.astar import GlobalPlanner
    from planner.sim.lidar import LaserConfig, simulate_scan
    from planner.sim.scenario import load_scenario
    from planner.types import Pose2D, Twist2D

    sc = load_scenario(HOUSE)
    params = default_params()
    grid = sc.map.grid
    pose = Pose2D(sc.start.x, sc.start.y, sc.start.theta)
    costmap = build_costmap(grid, params)
    plan = GlobalPlanner(costmap, planner_options(params)).create_plan(pose, sc.goal[:2])
    scan = simulate_scan(
        grid.data >= 65, grid.geometry, pose, LaserConfig(), rng=np.random.default_rng(0)
    )
    return {
        "np": np,
        "math": math,
        "scenario": sc,
        "params": params,
        "grid": grid,
        "pose": pose,
        "twist": Twist2D(),
        "goal": np.asarray(sc.goal[:2], dtype=np.float64),
        "costmap": costmap,
        "plan": plan,
        "path": plan.path,
        "scan": scan,
        "hits": scan.points_world(pose),
        "t": 0.0,
    }


def test_examples_are_found() -> None:
    assert len(EXAMPLES) >= 30


@pytest.mark.parametrize(("module", "code", "run"), EXAMPLES)
def test_example_runs(
    module: str, code: str, run: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    compiled = compile(code, f"<example in {module}>", "exec")
    if not run:
        return
    (tmp_path / "maps").symlink_to(ROOT / "maps")  # examples name the bundled files
    monkeypatch.chdir(tmp_path)
    namespace = dict(vars(importlib.import_module(module)))
    namespace.update(context())
    namespace["__name__"] = f"example_{module.replace('.', '_')}"
    exec(compiled, namespace)
