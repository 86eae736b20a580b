"""A pressure along the surface's own outward normal at each node (inflating for a positive
magnitude, sucking in for a negative one) within ``force_radius`` of ``center``; ``direction`` is
not used. Its region is the deformation sphere."""

from __future__ import annotations

import numpy as np

from .point import shape, weight

__all__ = ["direction", "shape", "weight"]


def direction(state, node_normal: np.ndarray) -> np.ndarray:
    """Each node's outward unit normal (the mesh's area-weighted vertex normals interpolated)."""
    return node_normal
