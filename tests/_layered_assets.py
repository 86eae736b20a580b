"""Generated production-like meshes for the real-asset tests (issue 15): many pieces, layers, folds.

Each returns (vertices, faces) and the poke(s) to try on it, as `benchmarks.asset_checks.Poke`.
"""

import numpy as np
import trimesh

from benchmarks.asset_checks import Poke


def _join(*parts):
    vs, fs, n = [], [], 0
    for v, f in parts:
        vs.append(np.asarray(v, float))
        fs.append(np.asarray(f) + n)
        n += len(v)
    return np.vstack(vs), np.vstack(fs)


def _unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x)


def _nearest_vertex(v, p):
    return v[int(np.argmin(np.linalg.norm(v - p, axis=1)))]


def sphere_with_eyes(radius=0.3):
    """A skin (unit icosphere) with two eyes (closed spheres sunk halfway into it) and a tooth (a
    tiny closed tetrahedron just under the skin); pokes on the skin between the eyes, on an eye, and
    at the tooth."""
    skin = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    d1, d2 = _unit([0.25, 0.25, 1.0]), _unit([-0.25, 0.25, 1.0])
    eye = trimesh.creation.icosphere(subdivisions=2, radius=0.06)
    tooth = trimesh.creation.box(extents=[0.01, 0.01, 0.01])
    t = _unit([0.0, -0.2, 1.0]) * 0.995
    v, f = _join((skin.vertices, skin.faces), (eye.vertices + 0.99 * d1, eye.faces),
                 (eye.vertices + 0.99 * d2, eye.faces), (tooth.vertices + t, tooth.faces))
    between = _nearest_vertex(skin.vertices, _unit([0.0, 0.25, 1.0]))
    on_eye = 0.99 * d1 + 0.06 * d1
    at_tooth = _nearest_vertex(skin.vertices, t)
    return (v, f), [Poke(between, -_unit(between), radius), Poke(on_eye, -d1, radius),
                    Poke(at_tooth, -_unit(at_tooth), radius)]


def body_with_strap(radius=0.3, n_theta=240, n_z=40):
    """A body (unit icosphere) with a strap: a band |z| < radius / 2 of the sphere 0.5 % of R larger,
    finer than the body; pokes on the strap and beside it."""
    body = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    r = 1.0 + 0.005 * radius
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    z = np.linspace(-radius / 2, radius / 2, n_z)
    T, Z = np.meshgrid(th, z, indexing="ij")
    rho = np.sqrt(r**2 - Z**2)
    pts = np.stack([rho * np.cos(T), rho * np.sin(T), Z], axis=-1).reshape(-1, 3)
    idx = np.arange(n_theta * n_z).reshape(n_theta, n_z)
    nxt = np.roll(idx, -1, axis=0)
    a, b, c, d = idx[:, :-1], nxt[:, :-1], nxt[:, 1:], idx[:, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    v, f = _join((body.vertices, body.faces), (pts, faces))
    on_strap = np.array([r, 0.0, 0.0])
    beside = _nearest_vertex(body.vertices, _unit([1.0, 0.0, 0.6]))
    return (v, f), [Poke(on_strap, [-1.0, 0.0, 0.0], radius), Poke(beside, -_unit(beside), radius)]


def _grid_sheet(x0, x1, y0, y1, n, z=0.0):
    x, y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n), indexing="ij")
    pts = np.stack([x, y, np.full_like(x, z)], axis=-1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return pts, faces


def overlapping_sheets(radius=0.5):
    """Two square sheets overlapping over most of the region, 0.5 % of R apart."""
    gap = 0.005 * radius
    v, f = _join(_grid_sheet(-1, 1, -1, 1, 41), _grid_sheet(-0.6, 1.4, -1, 1, 37, z=gap))
    return (v, f), [Poke(np.array([0.2, 0.0, gap]), [0, 0, -1.0], radius),
                    Poke(np.array([-0.1, 0.1, 0.0]), [0, 0, -1.0], radius)]


def folded_patch(radius=0.5, n=60):
    """One sheet folded over itself: a base, a half-round crest at x = 0.3 and a flap back over the
    base at 2 % of R above it, all inside the sphere around the poke; the mesh goes on past it."""
    a = 0.01 * radius  # crest radius
    base_len, flap_len = 1.3, 0.7  # base from x = -1 to 0.3, flap from 0.3 back to -0.4
    s_crest = np.pi * a
    s = np.linspace(0.0, base_len + s_crest + flap_len, n * 3)
    x = np.where(s <= base_len, -1.0 + s, 0.0)
    zz = np.zeros_like(s)
    on_crest = (s > base_len) & (s <= base_len + s_crest)
    phi = (s[on_crest] - base_len) / a
    x[on_crest] = 0.3 + a * np.sin(phi)
    zz[on_crest] = a - a * np.cos(phi)
    on_flap = s > base_len + s_crest
    x[on_flap] = 0.3 - (s[on_flap] - base_len - s_crest)
    zz[on_flap] = 2 * a
    y = np.linspace(-1, 1, n)
    S, Y = np.meshgrid(np.arange(s.size), y, indexing="ij")
    pts = np.stack([x[S], Y, zz[S]], axis=-1).reshape(-1, 3)
    idx = np.arange(s.size * n).reshape(s.size, n)
    a0, b0, c0, d0 = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a0, b0, c0], -1).reshape(-1, 3), np.stack([a0, c0, d0], -1).reshape(-1, 3)])
    return (pts, faces), [Poke(np.array([0.0, 0.0, 2 * a]), [0, 0, -1.0], radius)]


def _tube(radius, length, n_around, n_along, axis_z=(-1.0, 1.0)):
    th = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(*axis_z, n_along)
    T, Z = np.meshgrid(th, z, indexing="ij")
    pts = np.stack([radius * np.cos(T), radius * np.sin(T), Z], axis=-1).reshape(-1, 3)
    idx = np.arange(n_around * n_along).reshape(n_around, n_along)
    nxt = np.roll(idx, -1, axis=0)
    a, b, c, d = idx[:, :-1], nxt[:, :-1], nxt[:, 1:], idx[:, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return pts, faces


def limb_with_strap(radius=0.2):
    """A thin limb (an open tube of radius 0.1 along z) with a strap round it (a band of the tube
    0.5 % of R larger, |z| < 0.05): the region holds the strap's whole ring."""
    limb = _tube(0.1, 2.0, 64, 81)
    strap = _tube(0.1 + 0.005 * radius, 0.1, 128, 9, axis_z=(-0.05, 0.05))
    v, f = _join(limb, strap)
    return (v, f), [Poke(np.array([0.1 + 0.005 * radius, 0.0, 0.0]), [-1.0, 0.0, 0.0], radius)]
