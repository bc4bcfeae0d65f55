"""Per-run overhead (issue 17: 3): what a worker reuses across runs, and what a command
does not import."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from planner.sim.scenario import load_scenario
from planner.world.grid import OccupancyGrid

ROOT = Path(__file__).resolve().parents[2]


def test_simulators_on_one_map_share_its_clearance_and_ray_caster() -> None:
    sc = load_scenario(ROOT / "maps" / "scenarios" / "house.yaml")
    a = sc.make_simulator()
    b = sc.make_simulator(seed=3)
    assert a.static is b.static and a._caster is b._caster
    # the same cells in another grid object: shared too; other cells: built anew
    g = a.world
    same = OccupancyGrid(g.data.copy(), resolution=g.resolution, origin=g.origin)
    assert sc.with_changes().make_simulator().static is a.static
    edited = g.data.copy()
    edited[10:20, 10:20] = 100
    other = OccupancyGrid(edited, resolution=g.resolution, origin=g.origin)
    from planner.sim.simulator import _world_truth

    s_same, c_same = _world_truth(same, sc.params.costmap.lethal_threshold)
    s_other, c_other = _world_truth(other, sc.params.costmap.lethal_threshold)
    assert s_same is a.static and c_same is a._caster
    assert s_other is not a.static and bool(s_other.occupied[15, 15])
    assert not np.array_equal(c_other.segments, a._caster.segments)
    # reuse changes nothing: a run with shared pieces equals the first one
    assert a.run() == sc.make_simulator().run()


def test_run_builds_only_its_own_parser() -> None:
    """``run``'s parser leaves the tuning package (sweep, tune) and Pillow unimported."""
    code = (
        "import sys; from planner.cli.main import build_parser, _command_of;"
        "build_parser(_command_of(['run', 'x.yaml']));"
        "print(sorted(m for m in sys.modules if m.startswith(('planner.tuning', 'PIL',"
        " 'viser', 'matplotlib', 'dask', 'rosbags'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "[]"
