"""Mapless BARN worlds that need this issue's gap fixes (slow: whole runs)."""

from __future__ import annotations

import pytest

from planner.tuning.navbench import NavCase, run_case


@pytest.mark.slow
@pytest.mark.parametrize(
    ("world", "switch"),
    [(14, {"visible_lookahead": False}), (4, {"traps_only_when_blocked": False})],
)
def test_mapless_clutter_needs_the_gap_fixes(world: int, switch: dict[str, bool]) -> None:
    """Mapless at 0.5 m/s: with the fix off the robot gets stuck in front of a gap it fits
    through (aiming across a corner; a trap marked over the gap); with it on it reaches the
    goal."""
    import planner.tuning.navbench as nb
    from planner.config.params import with_values

    case = NavCase("barn", "mapless", 0.5, True, world)
    assert run_case(case)["status"] == "reached"
    sim, _ = nb._simulator(case)
    sim.set_params(with_values(sim.params, switch))
    sim.reset()
    assert sim.run().status != "reached"
