"""A force at a point: the pressure along ``direction`` on the nodes within ``force_radius`` of
``center``; its region is the deformation sphere around ``center``."""

from __future__ import annotations

import numpy as np

from .._tolerances import SPHERE_EDGE_TOL
from ..pipeline.shapes import Shape


def shape(state, scale: float = 1.0) -> Shape:
    """The deformation sphere (radius times ``scale``)."""
    a = np.asarray(state.center, dtype=float)
    return Shape(a, a, scale * float(state.deform_radius))


def within(distance: np.ndarray, radius: float) -> np.ndarray:
    """Nodes within ``radius`` (up to round-off); NaN distances compare False."""
    return distance <= radius * (1 + SPHERE_EDGE_TOL)


def weight(state, node_rest: np.ndarray, cells: bool = True) -> np.ndarray:
    """The part of each node's cell within the force radius of the center (`coverage`); with
    ``cells=False`` (the thesis's box) 1 on the nodes within it and 0 elsewhere."""
    dist = np.linalg.norm(node_rest - state.center, axis=-1)
    return coverage(dist, state.force_radius) if cells else within(dist, state.force_radius).astype(float)


def coverage(distance: np.ndarray, radius: float) -> np.ndarray:
    """The part of each node's grid cell that lies within ``radius``, from the nodes' distances.

    ``distance`` is the (M, N) distance of each node's rest position from the force (NaN off the
    surface). A node's cell is the h x h square around it; the edge of the force's ball crosses it
    where the distance reaches ``radius``. Across the cell the distance changes by about
    ``|d_u| + |d_v|`` (its central differences along u and v, one-sided at the surface's edge), the
    cell's width along the distance's gradient; the part inside is taken as the linear ramp
    ``clip(1/2 + (radius - d) / (|d_u| + |d_v|), 0, 1)``: 1 deep inside, 0 outside, exact for an edge
    along a grid line and right on average for any other. So the load's total is the pressure times
    the area of the surface within the force radius up to O(h^2), where counting the nodes inside
    (1 or 0) is off by O(h) with a sign that changes from one resolution to the next.
    Nodes off the surface (NaN) get 0; where no neighbour is on the surface, the node counts whole if
    it lies within the radius.
    """
    d = np.asarray(distance, dtype=float)
    width = _step(d, 0) + _step(d, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ramp = np.clip(0.5 + (radius - d) / width, 0.0, 1.0)
    sharp = within(d, radius).astype(float)
    out = np.where(width > 0, ramp, sharp)
    return np.where(np.isfinite(d), out, 0.0)


def _step(d: np.ndarray, axis: int) -> np.ndarray:
    """|the change of d over one grid step along ``axis``|: central, or one-sided where a neighbour
    is off the surface (NaN), NaN where both are."""
    pad = [(0, 0), (0, 0)]
    pad[axis] = (1, 1)
    e = np.pad(d, pad, constant_values=np.nan)
    lo = np.take(e, np.arange(0, d.shape[axis]), axis=axis)
    hi = np.take(e, np.arange(2, d.shape[axis] + 2), axis=axis)
    central = 0.5 * (hi - lo)
    fwd, back = hi - d, d - lo
    out = np.where(np.isfinite(central), central, np.where(np.isfinite(fwd), fwd, back))
    return np.abs(out)


def direction(state, node_normal: np.ndarray) -> np.ndarray:
    return state.direction
