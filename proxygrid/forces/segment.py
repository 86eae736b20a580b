"""A force along a segment (a finger or an edge pressing) from ``center`` to ``end``: its regions
are the capsules of the force and deformation radii around the segment, and its load is the
superposition of point forces all along it."""

from __future__ import annotations

import numpy as np

from ..pipeline.shapes import Shape, distance_to_segment
from .point import within


def shape(state, scale: float = 1.0) -> Shape:
    """The deformation capsule (radius times ``scale``)."""
    return Shape(np.asarray(state.center, dtype=float), np.asarray(state.end, dtype=float),
                 scale * float(state.deform_radius))


def line_weight(points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """The length of the segment a-b inside the ball of ``radius`` around each point, over 2 radius."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length == 0.0:
        return (np.linalg.norm(points - a, axis=-1) < radius).astype(float)
    e = d / length
    rel = points - a
    t0 = rel @ e
    y2 = np.einsum("...i,...i->...", rel, rel) - t0 * t0
    with np.errstate(invalid="ignore"):
        half = np.sqrt(np.maximum(radius * radius - y2, 0.0))
    chord = np.clip(t0 + half, 0.0, length) - np.clip(t0 - half, 0.0, length)
    return np.where(np.isfinite(chord), chord, 0.0) / (2.0 * radius)


def weight(state, node_rest: np.ndarray, cells: bool = True) -> np.ndarray:
    """The length of the segment within the force radius of each node over 2 force_radius (1 over
    the segment's middle, falling to 0 at the capsule's edge). It is continuous across the edge
    already, so ``cells`` (`point.weight`) changes nothing."""
    a, b = np.asarray(state.center, dtype=float), np.asarray(state.end, dtype=float)
    w = line_weight(node_rest, a, b, state.force_radius)
    return np.where(within(distance_to_segment(node_rest, a, b), state.force_radius), w, 0.0)


def direction(state, node_normal: np.ndarray) -> np.ndarray:
    return state.direction
