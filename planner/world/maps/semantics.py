"""ROS map semantics shared by loading and saving: which real loader's rules apply
(:mod:`planner.world.maps.loader_rules`), the default thresholds, the map modes and
map_saver's grey levels."""

from __future__ import annotations

from typing import Literal

from planner.world.maps.loader_rules import (
    DEFAULT_SEMANTICS,
    SEMANTICS,
    SEMANTICS_ALIASES,
    Semantics,
    resolve_semantics,
)

MapMode = Literal["trinary", "scale", "raw"]

DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
#: Grey levels written by map_saver.
SAVER_FREE = 254
SAVER_OCCUPIED = 0
SAVER_UNKNOWN = 205

_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_SEMANTICS: tuple[str, ...] = SEMANTICS

__all__ = [
    "DEFAULT_FREE_THRESH",
    "DEFAULT_OCCUPIED_THRESH",
    "DEFAULT_SEMANTICS",
    "SAVER_FREE",
    "SAVER_OCCUPIED",
    "SAVER_UNKNOWN",
    "SEMANTICS",
    "SEMANTICS_ALIASES",
    "MapMode",
    "Semantics",
    "resolve_semantics",
]
