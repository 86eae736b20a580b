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


def weight(state, node_rest: np.ndarray) -> np.ndarray:
    """1 on the nodes within the force radius of the center, 0 elsewhere."""
    dist = np.linalg.norm(node_rest - state.center, axis=-1)
    return within(dist, state.force_radius).astype(float)


def direction(state, node_normal: np.ndarray) -> np.ndarray:
    return state.direction
