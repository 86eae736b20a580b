"""Tests for proxygrid.pipeline.flatten.place: the closest point, the Jacobians and the turn to the u axis."""

import importlib

import numpy as np
import pytest
from _flatten_meshes import _jittered, sphere_cap

from proxygrid._errors import ProxygridError

place_mod = importlib.import_module("proxygrid.pipeline.flatten.place")
geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")


def test_closest_point_matches_trimesh():
    trimesh = pytest.importorskip("trimesh")
    v, f = sphere_cap(k=20)
    patch = geometry_mod.patch_geometry(v, f)
    rng = np.random.default_rng(4)
    queries = rng.normal(scale=1.5, size=(40, 3)) + [0.0, 0.0, 1.5]
    for q in queries:
        # the reference: trimesh's closest point on every face, the nearest of them
        on_each = trimesh.triangles.closest_point(v[f], np.broadcast_to(q, (len(f), 3)))
        d_each = np.linalg.norm(on_each - q, axis=1)
        face, bary = place_mod.closest_point(q, patch)
        assert np.all(bary >= 0) and np.isclose(bary.sum(), 1.0, atol=1e-12)
        p = bary @ v[f[face]]
        assert np.linalg.norm(q - p) == pytest.approx(d_each.min(), rel=1e-12)
        np.testing.assert_allclose(p, on_each[np.argmin(d_each)], atol=1e-9)


def test_jacobians_of_a_linear_map():
    g, f = _jittered(8, 1)
    v = np.column_stack([g, np.zeros(len(g))])  # in z = 0
    m = np.array([[1.5, 0.4], [-0.3, 0.8]])
    uv = v[:, :2] @ m.T + [2.0, -1.0]
    patch = geometry_mod.patch_geometry(v, f)
    sel = np.arange(0, len(f), 3)
    jac, det = place_mod.jacobians(patch, uv, sel)
    inv = np.vstack([np.linalg.inv(m), np.zeros((1, 2))])  # uv -> 3D
    np.testing.assert_allclose(jac, np.broadcast_to(inv, jac.shape), atol=1e-12)
    np.testing.assert_allclose(det, np.linalg.det(m) * patch.cross[sel, 2], rtol=1e-12)


def test_place_puts_the_anchor_at_zero_and_turns_u_to_the_axis():
    g, f = _jittered(10, 3)
    v = np.column_stack([g, np.zeros(len(g))])
    patch = geometry_mod.patch_geometry(v, f)
    a = 0.7
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    uv = v[:, :2] @ rot.T + [3.0, 1.0]  # a rigid map, turned and shifted
    center = np.array([0.41, 0.37, 0.25])  # above the sheet
    normal = np.array([0.0, 0.0, 1.0])
    at = place_mod.place(patch, uv, center, normal, np.array([1.0, 0.0, 0.2]))
    np.testing.assert_allclose(at.anchor, [0.41, 0.37, 0.0], atol=1e-12)
    np.testing.assert_allclose(at.uv, v[:, :2] - at.anchor[:2], atol=1e-12)
    np.testing.assert_allclose(at.u_dir, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(at.v_dir, [0.0, 1.0, 0.0], atol=1e-12)
    # no axis: the world axis least aligned with the normal (x before y on a tie)
    assert np.allclose(place_mod.place(patch, uv, center, normal, None).u_dir, [1.0, 0.0, 0.0])
    with pytest.raises(ProxygridError, match="u_axis"):
        place_mod.place(patch, uv, center, normal, np.array([0.0, 0.0, 2.0]))
