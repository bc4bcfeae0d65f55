"""Mapless BARN worlds that need this issue's gap fixes (slow: whole runs)."""

from __future__ import annotations

from typing import Any

import pytest

from planner.tuning.navbench import NavCase, run_case


@pytest.mark.slow
@pytest.mark.parametrize(
    ("world", "base", "switch"),
    [
        (17, {}, {"visible_lookahead": False}),
        (39, {}, {"rotate_in_place_angle": 0.785}),
    ],
)
def test_mapless_clutter_needs_the_gap_fixes(
    world: int, base: dict[str, Any], switch: dict[str, bool]
) -> None:
    """Mapless at 0.5 m/s: with the fix off the robot gets stuck in front of a gap it fits
    through (aiming across a corner; stopping to rotate in place
    whenever the field turns more than 45 degrees away, which at a gap's mouth swings it back
    and forth until the stuck detector gives up); with it on it reaches the goal."""
    import planner.tuning.navbench as nb
    from planner.config.params import with_values

    case = NavCase("barn", "mapless", 0.5, True, world, overrides=tuple(base.items()))
    assert run_case(case)["status"] == "reached"
    sim, _ = nb._simulator(case)
    sim.set_params(with_values(sim.params, switch))
    sim.reset()
    assert sim.run().status != "reached"
