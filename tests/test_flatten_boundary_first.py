"""Tests for proxygrid.pipeline.flatten.boundary_first: the boundary-first map against its defining property,
a zero log scale factor where lengths are kept (on the border, or where the surface leaves the
spheres), and its hand-over to the LSCM where it does not apply."""

import importlib

import numpy as np
import pytest
from _flatten_meshes import _area3, _signed_areas, sphere_cap

from proxygrid._errors import ProxygridError
from proxygrid.pipeline.flatten import flatten
from proxygrid.topology import border_halfedges

bff_mod = importlib.import_module("proxygrid.pipeline.flatten.boundary_first")
lscm_mod = importlib.import_module("proxygrid.pipeline.flatten.lscm")
geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")

R = 2.0  # the caps' sphere
APEX = np.array([0.0, 0.0, R])


def _border_ratios(k):
    """Border edges' (u,v) over 3D lengths of the boundary-first map (no spheres) of a 40 degree cap."""
    v, f = sphere_cap(k=k, radius=R, half_angle=40.0)
    patch = geometry_mod.patch_geometry(v, f)
    uv = bff_mod.bff_uv(patch, None)
    e = border_halfedges(f)
    ratio = np.linalg.norm(uv[e[:, 1]] - uv[e[:, 0]], axis=1) / np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    return ratio, uv, v, f


def test_without_spheres_border_lengths_are_kept_up_to_the_closing_and_the_area_scale():
    spreads = []
    for k in (16, 32, 64):
        ratio, uv, v, f = _border_ratios(k)
        # u = 0 on the border: every border edge keeps its 3D length, then the polygon is closed
        # with the least change of lengths and the whole map scaled to the 3D area (one factor)
        np.testing.assert_allclose(_signed_areas(uv, f).sum(), _area3(v, f).sum(), rtol=1e-12)
        spreads.append(np.abs(ratio / ratio.mean() - 1).max())
    # measured 3.9e-6, 8.9e-7, 1.5e-7 (175, 753, 3124 vertices): the closing correction vanishes
    # under refinement, at about second order
    assert max(spreads) < 1e-5, spreads
    assert spreads[0] > spreads[1] > spreads[2], spreads


def _cut_lengths(v, f, uv, center, radius):
    """3D and (u,v) lengths of the curve where the surface leaves the ball, as the piecewise linear
    map sees it: per face crossing the sphere, the segment between its two edges' exit points."""
    inside = np.linalg.norm(v - center, axis=1) < radius
    crossing = f[inside[f].sum(axis=1) % 3 != 0]
    ends3, ends2 = [], []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        i, j = crossing[:, a], crossing[:, b]
        cut = inside[i] != inside[j]
        i, j = np.where(inside[i], i, j), np.where(inside[i], j, i)
        e, p = v[j] - v[i], v[i] - center
        ee, pe, pp = (e * e).sum(1), (p * e).sum(1), (p * p).sum(1) - radius**2
        t = np.where(cut, (-pe + np.sqrt(np.maximum(pe * pe - ee * pp, 0.0))) / ee, np.nan)
        ends3.append(v[i] + t[:, None] * e)
        ends2.append(uv[i] + t[:, None] * (uv[j] - uv[i]))
    lengths = []
    for ends in (ends3, ends2):
        ends = np.stack(ends, axis=1)  # (faces, 3 edges, d), NaN on the edge that does not cross
        two = ends[~np.isnan(ends[:, :, 0])].reshape(len(crossing), 2, -1)
        lengths.append(np.linalg.norm(two[:, 1] - two[:, 0], axis=1).sum())
    return lengths


def _cut_error(k, degrees=25.0):
    """Relative error of the cut curve's (u,v) length, a cap cut by a ball about its apex."""
    theta = np.deg2rad(degrees)
    v, f = sphere_cap(k=k, radius=R, half_angle=40.0)
    radius = 2 * R * np.sin(theta / 2)  # the ball meets the sphere on the circle at polar angle theta
    near = np.linalg.norm(v - APEX, axis=1) < radius
    used, f = np.unique(f[near[f].any(axis=1)], return_inverse=True)  # the region's patch
    v, f = v[used], f.reshape(-1, 3)
    uv = bff_mod.bff_uv(geometry_mod.patch_geometry(v, f), bff_mod.Spheres(APEX[None], np.array([radius])))
    length3, length2 = _cut_lengths(v, f, uv, APEX, radius)
    return length2 / length3 - 1, length3 / (2 * np.pi * R * np.sin(theta)) - 1


def test_with_spheres_lengths_are_kept_where_the_surface_leaves_them():
    ks = np.array([16, 32, 64])
    errors = np.array([_cut_error(k)[0] for k in ks])
    # measured +6.9e-4, +1.7e-4, +4.2e-5 (k = 16, 32, 64; +1.2e-5 at 128): second order in h ~ 1/k
    assert np.all(np.abs(errors) < 1e-3), errors
    order = -np.polyfit(np.log(ks), np.log(np.abs(errors)), 1)[0]
    assert 1.7 < order < 2.5, (order, errors)


def test_applies_to_disks_only_and_hands_over_to_the_lscm():
    v, f = sphere_cap(k=16)
    patch = geometry_mod.patch_geometry(v, f)
    uv = bff_mod.boundary_first_uv(patch, None, None)
    np.testing.assert_array_equal(uv, bff_mod.bff_uv(patch, None))
    # an annulus (not a disk): None, and the flattener gives the LSCM, still reported as itself
    ring = f[np.linalg.norm(v[f].mean(axis=1)[:, :2], axis=1) > 0.3]
    used, ring = np.unique(ring, return_inverse=True)
    ring_patch = geometry_mod.patch_geometry(v[used], ring.reshape(-1, 3))
    assert bff_mod.bff_uv(ring_patch, None) is None
    lscm_uv = lscm_mod.lscm_uv(ring_patch, lscm_mod.default_pins(ring_patch))
    np.testing.assert_array_equal(bff_mod.boundary_first_uv(ring_patch, None, None), lscm_uv)
    fl = flatten(v[used], ring.reshape(-1, 3), center=[0.0, 0.0, 3.0], method="boundary-first")
    assert fl.method == "boundary-first" and not fl.flipped.any()


def test_spheres_are_checked():
    v, f = sphere_cap(k=8)
    for bad in ((np.zeros((2, 3)), np.ones(1)), (np.zeros((1, 3)), np.array([-1.0])), 3.0):
        with pytest.raises(ProxygridError, match="spheres"):
            flatten(v, f, center=APEX, method="boundary-first", spheres=bad)
