"""Plasticity: the part of a grid's elastic displacement beyond the yield becomes permanent.

With q the elastic displacement of a node, Y the yield and creep the rate, the permanent
displacement p grows by dp/dt = creep max(|q| - Y, 0) q/|q|; over a frame interval T, with the rate
held, exactly dp = (1 - e^(-creep T)) max(|q| - Y, 0) q/|q|, and q gives up dp.
"""

from __future__ import annotations

import math

import numpy as np


def plastic_flow(q: np.ndarray, limit: float, creep: float, interval: float) -> np.ndarray | None:
    """The (M, N, 3) permanent displacement over one frame interval, or None where nothing flows.

    Parameters
    ----------
    q : (M, N, 3) float
        The grid's elastic displacement.
    limit : float
        The yield Y, a length.
    creep : float
        Per second (>= 0).
    interval : float
        The frame interval, seconds.
    """
    mag = np.linalg.norm(q, axis=2)
    excess = np.maximum(mag - limit, 0.0)
    if not excess.any():
        return None
    fraction = -math.expm1(-creep * interval)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mag[..., None] > 0, (fraction * excess / mag)[..., None] * q, 0.0)
