"""Tests for proxygrid.pipeline.flatten.lscm: the least-squares conformal map, and libigl's as a reference."""

import importlib
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from _flatten_meshes import _area3, _signed_areas, _singular_ratio, flat_sheet, sphere_cap
from scipy.sparse import csgraph
from scipy.spatial.distance import pdist

from proxygrid.pipeline.flatten import flatten, lscm

lscm_mod = importlib.import_module("proxygrid.pipeline.flatten.lscm")
geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")
MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"


def test_lscm_on_flat_sheet_is_similarity_scaled_to_area():
    v, faces, _ = flat_sheet(k=12, seed=4)
    v = np.vstack([v, [[9.0, 9.0, 9.0]]])  # an unused vertex
    uv = lscm(v, faces)
    assert np.isnan(uv[-1]).all() and np.isfinite(uv[:-1]).all()
    np.testing.assert_allclose(pdist(uv[:-1]), pdist(v[:-1]), atol=1e-9)
    np.testing.assert_allclose(_signed_areas(uv, faces).sum(), _area3(v, faces).sum(), rtol=1e-12)
    uv2 = lscm(v, faces, pin=(0, 5))
    np.testing.assert_allclose(uv2[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(uv2[5, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(pdist(uv2[:-1]), pdist(v[:-1]), atol=1e-9)



def test_sphere_cap_conformal():
    v, faces = sphere_cap()
    f = flatten(v, faces, center=[0.0, 0.0, 3.0])
    assert f.method == "conformal"
    assert not f.flipped.any()
    area3 = _area3(v, faces).sum()
    np.testing.assert_allclose(_signed_areas(f.uv, faces).sum(), area3, rtol=1e-9)
    ratio = _singular_ratio(v, faces, f.uv)
    assert ratio.mean() < 1.05, ratio.mean()
    assert (_signed_areas(f.uv, faces) > 0).all()
    # The outward winding gives the outward normal; u, v, normal form a right-handed frame.
    np.testing.assert_allclose(f.normal, [0, 0, 1], atol=1e-2)
    assert np.cross(f.u_dir, f.v_dir) @ f.normal > 0.99
    # The apex is the closest point to the center and maps to (0, 0).
    np.testing.assert_allclose(np.linalg.norm(f.anchor), 2.0, rtol=1e-3)
    # The planar map of the same cap folds nowhere either but is not conformal.
    p = flatten(v, faces, center=[0.0, 0.0, 3.0], method="planar")
    assert p.method == "planar" and not p.flipped.any()
    assert _singular_ratio(v, faces, p.uv).mean() > ratio.mean()




# --------------------------------------------------------------------------- libigl's LSCM


def _unscaled(patch, pins):
    """Our LSCM before its scale to the 3D area: pins[0] at (0, 0), pins[1] at (|p1 - p0|, 0)."""
    uv = lscm_mod.lscm_uv(patch, pins)
    d = np.linalg.norm(patch.points[pins[1]] - patch.points[pins[0]])
    return uv * (d / uv[pins[1], 0]), d  # the scale is about the origin, where pins[0] sits


def _bunny_piece(center_vertex=5000, radius=0.02):
    """The connected piece, about center_vertex, of the bunny's faces with a vertex within radius."""
    from proxygrid import load_mesh

    path = MESHES / "stanford-bunny.obj"
    if not path.exists():
        pytest.skip(f"{path} not found")
    mesh = load_mesh(path)
    v, f = np.asarray(mesh.welded_vertices), np.asarray(mesh.welded_faces)
    near = np.linalg.norm(v - v[center_vertex], axis=1) < radius
    used, f = np.unique(f[near[f].any(axis=1)], return_inverse=True)
    f = f.reshape(-1, 3)
    graph = sp.coo_matrix((np.ones(2 * len(f)), (f[:, [0, 1]].ravel(), f[:, [1, 2]].ravel())),
                          shape=(len(used), len(used)))
    label = csgraph.connected_components(graph, directed=False)[1]
    f = f[label[f[:, 0]] == label[np.searchsorted(used, center_vertex)]]
    used2, f = np.unique(f, return_inverse=True)
    return v[used[used2]], f.reshape(-1, 3).astype(np.int64)


@pytest.mark.parametrize("surface", ["cap", "bunny"])
def test_lscm_equals_libigl_on_the_same_pins(surface):
    igl = pytest.importorskip("igl")
    if surface == "cap":
        v, faces = sphere_cap(k=36, half_angle=80.0)  # a strongly curved hemisphere-like cap
    else:
        v, faces = _bunny_piece()
    patch = geometry_mod.patch_geometry(v, faces)
    assert not patch.degenerate.any()
    pins = lscm_mod.default_pins(patch)
    ours, d = _unscaled(patch, pins)
    ref, _ = igl.lscm(v, faces, np.array(pins, dtype=np.int64), np.array([[0.0, 0.0], [d, 0.0]]))
    size = np.ptp(v, axis=0).max()
    # the same minimizer (libigl: Dirichlet energy minus signed area; here Levy's residuals), so
    # round-off only: measured 1.0e-12 (cap, 957 vertices) and 2.4e-12 (bunny piece, 967) of the size
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10 * size)
