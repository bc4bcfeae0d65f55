"""costmap_2d's cost <-> occupancy translation (``nav_msgs/OccupancyGrid`` of a costmap).

costmap_2d's ``Costmap2DPublisher`` publishes a costmap as an OccupancyGrid through a table:
0 (free) -> 0, 253 (inscribed) -> 99, 254 (lethal) -> 100, 255 (unknown) -> -1 and
``1 + 97 (c - 1) / 251`` (integer division) for the decaying costs 1..252, which RViz's
"costmap" colour scheme reads. :func:`occupancy_to_costmap` is its inverse on those values
(each occupancy value to the smallest cost that maps to it), so a costmap written to a bag
and read back keeps lethal, inscribed, free and unknown exactly and the decaying cost to
within one table step.

Example::

    import numpy as np

    cost = np.array([[0, 1, 128, 252, 253, 254, 255]], np.uint8)
    occ = costmap_to_occupancy(cost)
    assert occ.tolist() == [[0, 1, 50, 98, 99, 100, -1]]
    back = occupancy_to_costmap(occ)
    assert back[0, [0, 4, 5, 6]].tolist() == [0, 253, 254, 255]
    assert (costmap_to_occupancy(back) == occ).all()
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _translation_table() -> NDArray[np.int8]:
    """costmap_2d's cost -> occupancy table (Costmap2DPublisher)."""
    lut = np.zeros(256, dtype=np.int8)
    lut[0] = 0
    for i in range(1, 253):
        lut[i] = 1 + (97 * (i - 1)) // 251
    lut[253] = 99
    lut[254] = 100
    lut[255] = -1
    return lut


COST_TRANSLATION: NDArray[np.int8] = _translation_table()


def _inverse_table() -> NDArray[np.uint8]:
    """Occupancy (indexed by ``value & 0xFF``: -1 is 255) -> the smallest cost giving it."""
    inv = np.full(256, 255, dtype=np.uint8)  # values no cost maps to: unknown
    for c in range(254, -1, -1):  # descending, so the smallest cost wins
        inv[int(COST_TRANSLATION[c]) & 0xFF] = c
    inv[255] = 255
    return inv


_INVERSE: NDArray[np.uint8] = _inverse_table()


def costmap_to_occupancy(cost: NDArray[np.uint8]) -> NDArray[np.int8]:
    """Costmap values (0..255) as OccupancyGrid values for RViz's costmap colour scheme."""
    out: NDArray[np.int8] = COST_TRANSLATION[np.asarray(cost, dtype=np.uint8)]
    return out


def occupancy_to_costmap(occ: NDArray[np.integer]) -> NDArray[np.uint8]:
    """OccupancyGrid values of a published costmap (-1..100) back to costs (0..255); values
    no cost maps to read as unknown (255)."""
    out: NDArray[np.uint8] = _INVERSE[np.asarray(occ).astype(np.int16) & 0xFF]
    return out
