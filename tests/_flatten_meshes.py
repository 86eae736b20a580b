"""Meshes for the flattening tests (tests/test_flatten*.py): sheets, caps, bands, a hairpin."""

import numpy as np
from scipy.spatial import Delaunay


def _ccw(points2d, faces):
    """faces wound counter-clockwise in the plane."""
    p = points2d[faces]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    neg = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    faces = faces.copy()
    faces[neg] = faces[neg][:, [0, 2, 1]]
    return faces


def _jittered(k, seed, lo=0.0, hi=1.0):
    """A k x k grid of jittered points in [lo, hi]^2 and its Delaunay triangulation (ccw)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(lo, hi, k)
    g = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    g = g + rng.uniform(-0.3, 0.3, g.shape) * (hi - lo) / (k - 1)
    faces = Delaunay(g).simplices.astype(np.int64)
    return g, _ccw(g, faces)


def _rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def flat_sheet(k=20, seed=0):
    """A randomly triangulated unit square, rigidly moved into a random pose."""
    g, faces = _jittered(k, seed)
    rot = _rotation(seed + 100)
    v = np.column_stack([g, np.zeros(len(g))]) @ rot.T + np.array([0.3, -1.2, 2.0])
    return v, faces, rot


def sphere_cap(k=36, seed=1, radius=2.0, half_angle=40.0):
    """A cap of a sphere (apex on +z, outward winding), geodesic polar from a jittered disc."""
    g, faces = _jittered(k, seed, -1.0, 1.0)
    r = np.linalg.norm(g, axis=1)
    inside = r <= 1.0
    faces = faces[inside[faces].all(axis=1)]
    keep = np.unique(faces)
    remap = np.full(len(g), -1)
    remap[keep] = np.arange(len(keep))
    g, r, faces = g[keep], r[keep], remap[faces]
    theta = np.deg2rad(half_angle) * r
    phi = np.arctan2(g[:, 1], g[:, 0])
    v = radius * np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )
    return v, faces


def _band(n_around, n_across, twist):
    """Quads of a periodic band; twist glues the ends with the strip turned over."""
    i, j = np.meshgrid(np.arange(n_around), np.arange(n_across - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    i1 = (i + 1) % n_around
    j_next, j1_next = j, j + 1
    if twist:
        last = i1 == 0
        j_next = np.where(last, n_across - 1 - j, j)
        j1_next = np.where(last, n_across - 2 - j, j + 1)
    a = i * n_across + j
    b = i1 * n_across + j_next
    c = i1 * n_across + j1_next
    d = i * n_across + j + 1
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def cylinder_band(n_around=24, n_across=5):
    t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(0, 1, n_across)
    tt, zz = np.meshgrid(t, z, indexing="ij")
    v = np.column_stack([np.cos(tt).ravel(), np.sin(tt).ravel(), zz.ravel()])
    return v, _band(n_around, n_across, twist=False)


def moebius(n_around=30, n_across=4):
    t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    s = np.linspace(-0.3, 0.3, n_across)
    tt, ss = np.meshgrid(t, s, indexing="ij")
    rr = 1 + ss * np.cos(tt / 2)
    v = np.column_stack([(rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel(),
                         (ss * np.sin(tt / 2)).ravel()])
    return v, _band(n_around, n_across, twist=True)


def hairpin(n_len=30, n_bend=16, n_wide=6, radius=0.1, length=1.0, width=1.0):
    """A strip bent by 180 degrees over itself: developable, but its plane projection folds."""
    s_flat = length
    s_bend = np.pi * radius
    s = np.linspace(0, 2 * s_flat + s_bend, 2 * n_len + n_bend)
    y = np.linspace(0, width, n_wide)
    x = np.where(s < s_flat, s, np.where(s > s_flat + s_bend, 2 * s_flat + s_bend - s, 0))
    z = np.zeros_like(s)
    bend = (s >= s_flat) & (s <= s_flat + s_bend)
    a = (s[bend] - s_flat) / radius
    x[bend] = s_flat + radius * np.sin(a)
    z[bend] = radius * (1 - np.cos(a))
    z[s > s_flat + s_bend] = 2 * radius
    ss, yy = np.meshgrid(np.arange(len(s)), np.arange(n_wide), indexing="ij")
    v = np.column_stack([x[ss.ravel()], y[yy.ravel()], z[ss.ravel()]])
    i, j = np.meshgrid(np.arange(len(s) - 1), np.arange(n_wide - 1), indexing="ij")
    a0 = (i * n_wide + j).ravel()
    faces = np.concatenate(
        [np.column_stack([a0, a0 + n_wide, a0 + n_wide + 1]),
         np.column_stack([a0, a0 + n_wide + 1, a0 + 1])]
    )
    return v, faces


def _directed_edges_unique(faces):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return len(np.unique(e, axis=0)) == len(e)


def _signed_areas(uv, faces):
    p = uv[faces]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _area3(v, faces):
    p = v[faces]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def _singular_ratio(v, faces, uv):
    """Per face: largest over smallest singular value of the 3D -> uv Jacobian."""
    p, q = v[faces], uv[faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    x = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    n = np.cross(e1, e2)
    y = np.cross(n / np.linalg.norm(n, axis=1, keepdims=True), x)
    local = np.stack([np.einsum("ij,ij->i", e, b) for e in (e1, e2) for b in (x, y)], axis=1)
    xy = local.reshape(-1, 2, 2).transpose(0, 2, 1)  # columns: e1, e2 in the face frame
    duv = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=2)
    jac = duv @ np.linalg.inv(xy)
    s = np.linalg.svd(jac, compute_uv=False)
    return s[:, 0] / s[:, 1]
