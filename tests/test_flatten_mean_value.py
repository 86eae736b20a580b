"""Tests for proxygrid.pipeline.flatten.mean_value: the last-resort flattening that cannot fold."""

import importlib

import numpy as np
from scipy.spatial import Delaunay

from proxygrid.pipeline.flatten.mean_value import mean_value_embedding, mean_value_uv
from proxygrid.topology import border_halfedges, border_loops, cycle_order

geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")


def test_cycle_order_by_pointer_jumping():
    rng = np.random.default_rng(0)
    perm = rng.permutation(200) + 5
    order = cycle_order(np.c_[perm, np.roll(perm, -1)], 210)
    assert np.array_equal(order, np.roll(perm, -np.argmin(perm)))


def _cap_with_hole(seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (1500, 2))
    pts = pts[np.linalg.norm(pts, axis=1) < 1]
    tri = Delaunay(pts).simplices
    centroid = pts[tri].mean(axis=1)
    tri = tri[np.linalg.norm(centroid - [0.3, 0.2], axis=1) > 0.2]
    used = np.unique(tri)
    remap = np.full(len(pts), -1)
    remap[used] = np.arange(used.size)
    pts = pts[used]
    # a strongly curved cap (z on a sphere of radius 1.05): the planar projection is poor there
    return np.c_[pts, np.sqrt(1.05**2 - (pts**2).sum(axis=1))], remap[tri]


def test_curved_cap_with_a_hole_maps_one_to_one_with_its_area():
    P, F = _cap_with_hole(1)
    uv = mean_value_embedding(P, F, center=np.array([0.0, 0.0, 1.05]))
    d1, d2 = uv[F[:, 1]] - uv[F[:, 0]], uv[F[:, 2]] - uv[F[:, 0]]
    signed = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    assert np.all(signed > 0)
    area3 = 0.5 * np.linalg.norm(np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]]), axis=1).sum()
    assert abs(0.5 * signed.sum() / area3 - 1) < 1e-12


def test_the_outer_loop_lies_on_a_circle_and_the_hole_is_closed_inside():
    P, F = _cap_with_hole(2)
    center = np.array([0.0, 0.0, 1.05])
    patch = geometry_mod.patch_geometry(P, F)
    uv = mean_value_uv(patch, center, None)
    np.testing.assert_array_equal(uv, mean_value_embedding(P, F, center=center))
    edges = border_halfedges(F)
    loop, length = border_loops(P, edges)
    rim = np.unique(edges[loop == np.argmax(length)])
    hole = np.unique(edges[loop != np.argmax(length)])
    # the rim (farthest from the center) on a circle about the origin, spaced by 3D arc length
    r = np.linalg.norm(uv[rim], axis=1)
    np.testing.assert_allclose(r, r.mean(), rtol=1e-12)
    order = cycle_order(edges[loop == np.argmax(length)], len(P))
    turn = np.mod(np.diff(np.arctan2(uv[order, 1], uv[order, 0])), 2 * np.pi)
    seg = np.linalg.norm(P[order[1:]] - P[order[:-1]], axis=1)
    np.testing.assert_allclose(turn, 2 * np.pi * seg / length.max(), rtol=1e-9)
    # the hole's border inside it
    assert np.linalg.norm(uv[hole], axis=1).max() < 0.9 * r.mean()
