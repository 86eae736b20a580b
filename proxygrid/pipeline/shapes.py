"""The regions forces act on: spheres around a point, capsules around a segment (line forces).

A shape is (a, b, radius): the points closer than ``radius`` to the segment from a to b (a sphere
when a == b). Everything here is vectorized over points; the loops run over shapes only.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from .._tolerances import EXIT_BISECTIONS, TINY



class Shape(NamedTuple):
    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def is_sphere(self) -> bool:
        return bool(np.array_equal(self.a, self.b))


def distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` (..., 3) to the segment a-b (a point when a == b)."""
    d = b - a
    dd = float(d @ d)
    if dd == 0.0:
        return np.linalg.norm(points - a, axis=-1)
    t = np.clip(((points - a) @ d) / dd, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[..., None] * d), axis=-1)


def segment_distance(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> float:
    """The distance between two segments (points when their ends coincide); Ericson's closest points."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    eps = TINY
    if a <= eps and e <= eps:
        return float(np.linalg.norm(r))
    if a <= eps:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= eps:
            t, s = 0.0, min(max(-c / a, 0.0), 1.0)
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return float(np.linalg.norm((a0 + s * d1) - (b0 + t * d2)))


def overlap(p: Shape, q: Shape) -> bool:
    """Whether two shapes' regions overlap."""
    return segment_distance(p.a, p.b, q.a, q.b) < p.radius + q.radius


def sample_spheres(shape: Shape, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Centers along the segment at most ``spacing`` apart, and the radius of the balls around them
    that cover the shape (their union holds the capsule)."""
    length = float(np.linalg.norm(shape.b - shape.a))
    if length == 0.0:
        return shape.a[None, :], float(shape.radius)
    n = int(math.ceil(length / spacing)) + 1
    t = np.linspace(0.0, 1.0, n)
    step = length / (n - 1)
    centers = shape.a + t[:, None] * (shape.b - shape.a)
    return centers, float(math.hypot(shape.radius, step / 2))


def inside_any(points: np.ndarray, shapes: Sequence[Shape]) -> np.ndarray:
    """Whether each point lies strictly inside any of the shapes."""
    inside = np.zeros(len(points), dtype=bool)
    for s in shapes:
        rest = ~inside
        if not rest.any():
            break
        inside[rest] = distance_to_segment(points[rest], s.a, s.b) < s.radius
    return inside




def chord_exits(a: np.ndarray, d: np.ndarray, shapes: Sequence[Shape]) -> np.ndarray:
    """For chords a + t d, the largest among the shapes that hold a of the t at which the chord
    leaves that shape (0 where none holds a): for a sphere the exact larger root of the quadratic
    (which may exceed 1), for a capsule the first exit in [0, 1] by bisection (1 if the chord ends
    inside)."""
    best = np.zeros(len(a))
    for sh in shapes:
        if sh.is_sphere:
            f = a - sh.a
            A = np.einsum("ij,ij->i", d, d)
            B = 2 * np.einsum("ij,ij->i", f, d)
            C = np.einsum("ij,ij->i", f, f) - sh.radius * sh.radius
            disc = B * B - 4 * A * C
            ok = (C < 0) & (A > 0) & (disc >= 0)
            t = np.zeros(len(a))
            t[ok] = (-B[ok] + np.sqrt(disc[ok])) / (2 * A[ok])
            best = np.maximum(best, t)
            continue
        inside = distance_to_segment(a, sh.a, sh.b) < sh.radius
        if not inside.any():
            continue
        a_in, d_in = a[inside], d[inside]
        lo, hi = np.zeros(len(a_in)), np.ones(len(a_in))
        out_at_end = distance_to_segment(a_in + d_in, sh.a, sh.b) >= sh.radius
        for _ in range(EXIT_BISECTIONS):
            mid = (lo + hi) / 2
            out = distance_to_segment(a_in + mid[:, None] * d_in, sh.a, sh.b) >= sh.radius
            hi = np.where(out, mid, hi)
            lo = np.where(out, lo, mid)
        best[inside] = np.maximum(best[inside], np.where(out_at_end, (lo + hi) / 2, 1.0))
    return best
