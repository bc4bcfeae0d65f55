"""``apf_local`` takes ``adaptive_rho0``'s clearance from the same combined static + obstacle
layers as the simulator: with ``use_obstacle_layer`` it keeps its own layer from ``/scan``
(GlobalNavigator.observe, as astar_global) and a plan along a wall the map does not have
gets the wall's clearance; without the layer, the static map's (no wall: rho0 in full)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

from planner.config.params import Params
from planner.ros1.launch import REPO_ROOT, stop_process

pytestmark = pytest.mark.ros

NODE = REPO_ROOT / "ros" / "hybrid_planner_ros" / "nodes" / "apf_local_planner.py"
ROSPARAM = "/usr/bin/rosparam"


def _run(g: Any, layer: bool) -> dict[str, Any]:
    tag = "on" if layer else "off"
    for name, value in (
        ("use_obstacle_layer", "true" if layer else "false"),
        ("update_frequency", "0.0"),
    ):
        subprocess.run(
            [ROSPARAM, "set", f"/obstacle_layer/{name}", value],
            env=g.env,
            check=True,
            timeout=60,
            capture_output=True,
        )
    node = g.procs.start(f"apf_{tag}", [str(g.python), str(NODE), "__name:=apf_local"])
    out = g.tmp / f"apf_layers_{tag}.json"
    probe = g.procs.start(
        f"probe_{tag}",
        [str(g.python), str(Path(__file__).with_name("apf_layers_probe.py")), "--out", str(out)],
    )
    try:
        probe.wait(timeout=100.0)
    except subprocess.TimeoutExpired:
        pass
    stop_process(probe, grace=2.0)
    stop_process(node, grace=5.0)
    assert out.exists(), (
        f"{g.procs.log(f'probe_{tag}')[-3000:]}\n{g.procs.log(f'apf_{tag}')[-3000:]}"
    )
    data: dict[str, Any] = json.loads(out.read_text())
    data["log"] = g.procs.log(f"apf_{tag}")
    return data


def _late(data: dict[str, Any]) -> list[float]:
    """The repulsion ranges three plans after the node's first marker."""
    samples = data["rho0"]
    return [r for k, r in samples if k >= samples[0][0] + 3] if samples else []


def test_apf_local_takes_the_plans_clearance_on_the_obstacle_layer(ros_graph: Any) -> None:
    rho0 = Params().local_planner.rho0  # 0.45 m; the wall is 0.35 m from the path
    on = _run(ros_graph, layer=True)
    late = _late(on)  # a few plans on (the layer has the wall)
    assert late, on
    # the plan's clearance on the combined layers: from the path's cell centre (row 40) to
    # the wall's (row 47), less half a cell, as in the simulator
    assert max(late) == pytest.approx(0.35 - 0.025, abs=0.01), on["rho0"]
    off = _run(ros_graph, layer=False)
    late_off = _late(off)
    assert late_off and min(late_off) == pytest.approx(rho0), off["rho0"]
