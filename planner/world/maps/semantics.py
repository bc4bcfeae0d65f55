"""ROS map semantics shared by loading and saving: the ``nav2`` / ``ros1`` threshold tests,
the default thresholds, the map modes and map_saver's grey levels."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

Semantics = Literal["nav2", "ros1"]
MapMode = Literal["trinary", "scale", "raw"]

DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
#: Grey levels written by map_saver.
SAVER_FREE = 254
SAVER_OCCUPIED = 0
SAVER_UNKNOWN = 205

_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_SEMANTICS: tuple[str, ...] = ("nav2", "ros1")


def _is_free(occ: NDArray[np.float64], free_thresh: float, semantics: str) -> NDArray[np.bool_]:
    """The free test of the note: ros1 strict ``<``, nav2 inclusive ``<=``."""
    if semantics == "ros1":
        return occ < free_thresh
    return occ <= free_thresh


def _is_occupied(
    occ: NDArray[np.float64], occupied_thresh: float, semantics: str
) -> NDArray[np.bool_]:
    """The occupied test of the note: ros1 strict ``>``, nav2 inclusive ``>=``."""
    if semantics == "ros1":
        return occ > occupied_thresh
    return occ >= occupied_thresh
