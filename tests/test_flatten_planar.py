"""Tests for proxygrid.pipeline.flatten.planar: the projection on the fitted plane."""

import importlib

import numpy as np
from _flatten_meshes import _area3, _signed_areas, flat_sheet, sphere_cap
from _sheets import sheet
from scipy.spatial.distance import pdist

from proxygrid.pipeline.flatten import planar

planar_mod = importlib.import_module("proxygrid.pipeline.flatten.planar")
geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")


def test_planar_projects_onto_fitted_plane():
    v, faces, rot = flat_sheet(k=12, seed=5)
    v = np.vstack([v, [[9.0, 9.0, 9.0]]])
    uv = planar(v, faces)
    assert np.isnan(uv[-1]).all()
    np.testing.assert_allclose(pdist(uv[:-1]), pdist(v[:-1]), atol=1e-12)
    assert (_signed_areas(uv, faces) > 0).all()
    # On a curved cap: orthogonal projection shrinks the area, keeps the orientation.
    vc, fc = sphere_cap(k=16)
    uvc = planar(vc, fc)
    s = _signed_areas(uvc, fc)
    assert (s > 0).all()
    assert s.sum() < _area3(vc, fc).sum()
    # It is an orthogonal projection: uv = v M + t with M^T M = I, along the cap's axis.
    sol, *_ = np.linalg.lstsq(np.column_stack([vc, np.ones(len(vc))]), uvc, rcond=None)
    m = sol[:3]
    np.testing.assert_allclose(np.column_stack([vc, np.ones(len(vc))]) @ sol, uvc, atol=1e-12)
    np.testing.assert_allclose(m.T @ m, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(np.cross(m[:, 0], m[:, 1]), [0, 0, 1], atol=1e-2)




def test_planar_uv_is_the_frame_of_largest_spread():
    # a 3:1 sheet in z = 0, wound counter-clockwise about +z: e1 = +x (largest spread, largest
    # component positive), n = +z, e2 = n x e1 = +y, about the area-weighted centroid
    pts, faces = sheet(9)
    pts = pts * [3.0, 1.0, 1.0] + [0.4, -0.2, 0.0]
    patch = geometry_mod.patch_geometry(pts, faces)
    uv = planar_mod.planar_uv(patch, None, None)
    centroid = (_area3(pts, faces) @ pts[faces].mean(axis=1)) / _area3(pts, faces).sum()
    np.testing.assert_allclose(uv, pts[:, :2] - centroid[:2], atol=1e-12)
    # the center and the spheres do not enter; the public function is the same map, scattered
    far = planar_mod.planar_uv(patch, np.array([5.0, 5.0, 5.0]), (np.zeros((1, 3)), np.ones(1)))
    np.testing.assert_array_equal(far, uv)
    np.testing.assert_array_equal(planar(pts, faces), uv)
    # wound the other way the normal turns, and (u, v) are mirrored to keep the faces counter-clockwise
    back = planar(pts, faces[:, [0, 2, 1]])
    assert (_signed_areas(back, faces[:, [0, 2, 1]]) > 0).all()
