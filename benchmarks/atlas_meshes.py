"""Generated surfaces one flat map cannot hold (issue 29): a capped tube, a finger standing on a
plane. Made here, for the atlas's tests and benchmarks; nothing is read from elsewhere."""

from __future__ import annotations

import numpy as np


def tube(radius: float = 0.25, length: float = 4.0, around: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A closed tube along z: ``around`` vertices round each ring, rings spaced like the edges
    round them and staggered by half a step (near-equilateral triangles), each end capped by a fan
    to its centre; outward winding. (vertices, faces)."""
    rings = int(round(length / (2 * np.pi * radius / around))) + 1
    v, f = rings_surface(np.full(rings, radius), np.linspace(-length / 2, length / 2, rings), around,
                         tip=length / 2, base=-length / 2)
    return v, _outward(v, f)


def rings_surface(radius: np.ndarray, z: np.ndarray, around: int, tip: float | None = None,
                  base: float | None = None):
    """A surface of revolution about z through rings (radius[k], z[k]), ``around`` vertices each,
    consecutive rings joined by strips of triangles (each ring turned half a step from the last, each
    quad split along its shorter diagonal), closed by a fan to the point (0, 0, base) before the
    first ring and to (0, 0, tip) after the last when given (those points numbered after the
    rings', base first); an end not closed is an open border. Faces as the strips make them (the
    callers wind them). (vertices, faces)."""
    rings = len(radius)
    theta = np.arange(around)[:, None] * 2 * np.pi / around + (np.arange(rings)[None, :] % 2) * np.pi / around
    v = np.column_stack([(radius[None, :] * np.cos(theta)).ravel(), (radius[None, :] * np.sin(theta)).ravel(),
                         np.broadcast_to(z[None, :], theta.shape).ravel()])
    idx = np.arange(around * rings).reshape(around, rings)
    nxt = np.roll(idx, -1, axis=0)
    a, b, c, d = idx[:, :-1], nxt[:, :-1], nxt[:, 1:], idx[:, 1:]
    even = (np.arange(rings - 1) % 2 == 0)[None, :].repeat(around, axis=0)
    t1 = np.where(even[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1)).reshape(-1, 3)
    t2 = np.where(even[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1)).reshape(-1, 3)
    f = [t1, t2]
    if base is not None:
        f.append(np.stack([idx[:, 0], np.full(around, len(v)), nxt[:, 0]], -1))
        v = np.vstack([v, [0.0, 0.0, base]])
    if tip is not None:
        f.append(np.stack([idx[:, -1], nxt[:, -1], np.full(around, len(v))], -1))
        v = np.vstack([v, [0.0, 0.0, tip]])
    return v, np.concatenate(f)


def finger(radius: float = 0.25, height: float = 1.0, plane: float = 1.5, around: int = 48):
    """A finger standing on a plane: the disc of radius ``plane`` at z = 0 with a hole of the
    finger's ``radius``, the cylinder from z = 0 to ``height``, a hemispherical tip; one surface,
    its open border the plane's rim, wound so the normals point up on the plane and out on the
    finger. (vertices, faces)."""
    step = 2 * np.pi * radius / around
    # the plane: rings from the rim in to the hole, spaced as the edges round each (geometric)
    r = [plane]
    while r[-1] * (1 - 2 * np.pi / around) > radius * (1 + 1e-9):
        r.append(r[-1] * (1 - 2 * np.pi / around))
    r = np.r_[np.array(r[:-1]), radius]
    zp = np.zeros(len(r))
    zc = np.linspace(0.0, height, int(round(height / step)) + 1)[1:]
    ang = np.linspace(0.0, np.pi / 2, int(round(np.pi / 2 * radius / step)) + 1)[1:-1]
    radius_all = np.r_[r, np.full(len(zc), radius), radius * np.cos(ang)]
    z_all = np.r_[zp, zc, height + radius * np.sin(ang)]
    v, f = rings_surface(radius_all, z_all, around, tip=height + radius)
    # normals: up on the plane, away from the axis on the finger
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    c = v[f].mean(axis=1)
    want = np.column_stack([c[:, 0], c[:, 1], np.maximum(c[:, 2] - height, 0.0)])  # out on the finger
    want[c[:, 2] < 1e-9] = (0.0, 0.0, 1.0)  # up on the plane
    flip = np.einsum("ij,ij->i", n, want) < 0
    f = f.copy()
    f[flip] = f[flip][:, [0, 2, 1]]
    return v, f


def _outward(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The faces wound so their normals point away from the z axis (or along it on the caps)."""
    c = v[f].mean(axis=1)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    radial = np.column_stack([c[:, 0], c[:, 1], np.where(np.hypot(c[:, 0], c[:, 1]) < 1e-9, c[:, 2], 0.0)])
    flip = np.einsum("ij,ij->i", n, radial) < 0
    f = f.copy()
    f[flip] = f[flip][:, [0, 2, 1]]
    return f
