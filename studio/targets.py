"""What a studio can show: a scenario YAML or a bare map YAML (a "target"), and the bundled
entries of the map / scenario dropdown (``maps/scenarios/*.yaml``, then ``maps/*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import planner
from planner.config.params import Params
from planner.errors import ScenarioError
from planner.sim.scenario import Scenario
from planner.sim.scenario import load_target as load_map_or_scenario
from studio import files as F

REPO_ROOT = Path(planner.__file__).resolve().parent.parent
MAPS_DIR = REPO_ROOT / "maps"
SCENARIOS_DIR = MAPS_DIR / "scenarios"
DEFAULT_SCENARIO = SCENARIOS_DIR / "house.yaml"


@dataclass(frozen=True)
class Entry:
    """One item of the map / scenario dropdown."""

    label: str
    path: Path
    kind: str  # "scenario", "map", "upload" or "session"


def bundled_entries() -> list[Entry]:
    out = [
        Entry(f"scenario: {p.stem}", p, "scenario") for p in sorted(SCENARIOS_DIR.glob("*.yaml"))
    ]
    out += [Entry(f"map: {p.stem}", p, "map") for p in sorted(MAPS_DIR.glob("*.yaml"))]
    return out


def load_target(path: Path, *, params: Params | None = None) -> tuple[Scenario, str]:
    """A scenario YAML, a bare map YAML or a session zip -> (scenario, kind). Raises
    HybridPlannerError."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(f"{p}: no such file")
    if p.is_dir():
        raise ScenarioError(f"{p}: is a directory, expected a map or scenario YAML")
    if p.suffix.lower() == ".zip":
        from planner.sim.session import load_session

        return load_session(p, base_params=params), "session"
    if p.suffix.lower() not in F.YAML_SUFFIXES:
        raise ScenarioError(
            f"{p}: expected a map YAML, a scenario YAML (.yaml) or a session zip (.zip)"
        )
    sc = load_map_or_scenario(p, params=params)  # told apart by the parsed keys, not the text
    return sc, ("scenario" if sc.path is not None else "map")


def resolve_target(target: str | Path | None) -> tuple[Scenario, Entry]:
    path = DEFAULT_SCENARIO if target is None else Path(target)
    sc, kind = load_target(path)
    resolved = path.resolve()
    for e in bundled_entries():
        if e.path.resolve() == resolved:
            return sc, e
    return sc, Entry(f"file: {path.name}", resolved, kind)
