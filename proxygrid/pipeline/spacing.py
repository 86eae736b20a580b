"""The proxy grid's spacing and node count from the options (DESIGN.md "the grid"): the grid stage
lays its grids with these, the flattening resolves their spacing and the budget sizes them before
anything is built; here so that none of them enters another's stage to ask."""

from __future__ import annotations

import math

from .._tolerances import GRID_FIT_TOL


def grid_size(half_width: float, resolution: int | None, spacing: float | None) -> tuple[float, int]:
    """(h, nodes per side) for a square of half-width ``half_width`` plus one node on every side.

    With ``resolution`` nodes per side, h = 2 W / (resolution - 3). With ``spacing`` h, the node count
    is odd so that a node sits on the center: 2 ceil(W / h) + 3.
    """
    if spacing is not None:
        h = float(spacing)
        return h, 2 * int(math.ceil(half_width / h - GRID_FIT_TOL)) + 3
    return 2.0 * half_width / (resolution - 3), int(resolution)


def box_grid_size(radius: float, resolution: int | None, spacing: float | None) -> tuple[float, int]:
    """(h, nodes per side) of the box region: the square [-R, R]^2 itself, its border the fixed ring.

    With ``resolution`` n, h = 2 R / (n - 1); with ``spacing`` h, the square grows to the next whole
    number of steps, 2 ceil(R / h) + 1 nodes, so a node sits on the center.
    """
    if spacing is not None:
        h = float(spacing)
        return h, 2 * int(math.ceil(radius / h - GRID_FIT_TOL)) + 1
    return 2.0 * radius / (resolution - 1), int(resolution)
