"""Tests for proxygrid.pipeline.flatten: orientation, the dispatcher and its fallbacks, placement, folds."""

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest
from _flatten_meshes import (
    _area3,
    _directed_edges_unique,
    _jittered,
    _signed_areas,
    _singular_ratio,
    cylinder_band,
    flat_sheet,
    hairpin,
    moebius,
    sphere_cap,
)
from scipy.spatial.distance import pdist

import proxygrid.pipeline.flatten as fl_mod
from proxygrid._errors import ProxygridError
from proxygrid.pipeline.flatten import FLIP_TOL, Flattening, flatten, flipped_faces, lscm, orient_faces, planar
from proxygrid.registry import PROJECTIONS, flatten_order

# the submodules by name: the package's `lscm` and `planar` are the functions of the same name
lscm_mod = importlib.import_module("proxygrid.pipeline.flatten.lscm")
planar_mod = importlib.import_module("proxygrid.pipeline.flatten.planar")
mean_value_mod = importlib.import_module("proxygrid.pipeline.flatten.mean_value")
geometry_mod = importlib.import_module("proxygrid.pipeline.flatten.geometry")
boundary_first_mod = importlib.import_module("proxygrid.pipeline.flatten.boundary_first")


# --------------------------------------------------------------------------- orient_faces


@pytest.mark.parametrize("mesh", ["cap", "cylinder"])
def test_orient_faces_fixes_random_flips(mesh):
    v, faces = sphere_cap() if mesh == "cap" else cylinder_band()
    assert _directed_edges_unique(faces)
    rng = np.random.default_rng(7)
    bad = rng.random(len(faces)) < 0.35
    scrambled = faces.copy()
    scrambled[bad] = scrambled[bad][:, [0, 2, 1]]
    assert not _directed_edges_unique(scrambled)
    fixed, consistent = orient_faces(scrambled)
    assert consistent
    assert fixed.dtype == np.int64
    assert _directed_edges_unique(fixed)
    # Fewer than half were flipped: the majority winding, i.e. the original faces, comes back.
    np.testing.assert_array_equal(fixed, faces)


def test_orient_faces_majority_and_pieces():
    v, faces = sphere_cap()
    reversed_ = faces[:, [0, 2, 1]]
    rng = np.random.default_rng(3)
    bad = rng.random(len(faces)) < 0.3
    mixed = np.where(bad[:, None], faces, reversed_)  # 70 % reversed
    # Two pieces: the mixed cap and a second, shifted copy of the scrambled original.
    two = np.concatenate([mixed, np.where(bad[:, None], reversed_, faces) + len(v)])
    fixed, consistent = orient_faces(two)
    assert consistent
    np.testing.assert_array_equal(fixed[: len(faces)], reversed_)
    np.testing.assert_array_equal(fixed[len(faces):], faces + len(v))


def test_orient_faces_moebius_not_consistent():
    _, faces = moebius()
    fixed, consistent = orient_faces(faces)
    assert not consistent
    assert fixed.shape == faces.shape
    again, _ = orient_faces(faces)
    np.testing.assert_array_equal(fixed, again)


def test_orient_faces_nonmanifold_does_not_crash():
    faces = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 1, 5]])
    fixed, consistent = orient_faces(faces)
    assert fixed.shape == (4, 3)
    assert isinstance(consistent, bool)


def test_orient_faces_deterministic():
    _, faces = cylinder_band()
    rng = np.random.default_rng(0)
    bad = rng.random(len(faces)) < 0.5
    faces[bad] = faces[bad][:, [0, 2, 1]]
    a, _ = orient_faces(faces)
    b, _ = orient_faces(faces.copy())
    np.testing.assert_array_equal(a, b)


# --------------------------------------------------------------------------- maps


def test_flat_sheet_conformal_equals_planar_and_is_rigid():
    v, faces, rot = flat_sheet()
    center = v.mean(axis=0) + 0.2 * rot[:, 2]  # off the surface
    a = flatten(v, faces, center=center, method="conformal")
    b = flatten(v, faces, center=center, method="planar")
    assert a.method == "conformal" and b.method == "planar"
    assert not a.flipped.any() and not b.flipped.any()
    np.testing.assert_allclose(a.uv, b.uv, atol=1e-9)
    d3 = pdist(v)
    np.testing.assert_allclose(pdist(a.uv), d3, atol=1e-9)
    np.testing.assert_allclose(pdist(b.uv), d3, atol=1e-9)
    np.testing.assert_allclose(np.abs(a.normal @ rot[:, 2]), 1.0, atol=1e-12)
    # The center's projection onto the sheet maps to (0, 0).
    np.testing.assert_allclose(a.anchor, center - 0.2 * rot[:, 2], atol=1e-12)



def test_reversed_winding_flips_normal_not_orientation():
    v, faces = sphere_cap(k=20)
    a = flatten(v, faces, center=[0, 0, 3.0])
    b = flatten(v, faces[:, [0, 2, 1]], center=[0, 0, 3.0])
    np.testing.assert_allclose(b.normal, -a.normal, atol=1e-12)
    assert not b.flipped.any()
    assert (_signed_areas(b.uv, b.faces) > 0).all()
    assert np.cross(b.u_dir, b.v_dir) @ b.normal > 0.99


def test_u_axis_rotates_the_map():
    v, faces, rot = flat_sheet(seed=2)
    n = rot[:, 2]
    center = v.mean(axis=0)
    axis = np.array([0.3, -0.5, 0.8])
    f = flatten(v, faces, center=center, u_axis=axis, method="conformal")
    t = axis - (axis @ f.normal) * f.normal
    t = t / np.linalg.norm(t)
    np.testing.assert_allclose(f.u_dir, t, atol=1e-9)
    np.testing.assert_allclose(f.v_dir, np.cross(f.normal, t), atol=1e-9)
    np.testing.assert_allclose(np.abs(f.normal @ n), 1.0, atol=1e-12)
    # uv is the isometry (x - anchor) -> ((x - anchor) . u_dir, (x - anchor) . v_dir).
    d = v - f.anchor
    np.testing.assert_allclose(f.uv[:, 0], d @ t, atol=1e-9)
    np.testing.assert_allclose(f.uv[:, 1], d @ np.cross(f.normal, t), atol=1e-9)
    # Another axis turns the same map rigidly about (0, 0).
    g = flatten(v, faces, center=center, u_axis=np.cross(f.normal, t), method="planar")
    np.testing.assert_allclose(g.uv, f.uv @ np.array([[0.0, -1.0], [1.0, 0.0]]), atol=1e-9)


def test_default_u_axis_is_world_axis_least_aligned_with_normal():
    g, faces = _jittered(12, 8)
    a = np.deg2rad(20)
    tilt = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    v = np.column_stack([g, np.zeros(len(g))]) @ tilt.T
    f = flatten(v, faces, center=v.mean(axis=0))
    np.testing.assert_allclose(f.normal, tilt[:, 2], atol=1e-12)
    np.testing.assert_allclose(f.u_dir, [1, 0, 0], atol=1e-9)
    # Turned by 90 degrees about z, the least aligned world axis is y.
    turn = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    f2 = flatten(v @ turn.T, faces, center=v.mean(axis=0) @ turn.T)
    np.testing.assert_allclose(f2.u_dir, [0, 1, 0], atol=1e-9)


@pytest.mark.parametrize("method", ["conformal", "planar"])
def test_deterministic_and_vertex_order_independent(method):
    v, faces = sphere_cap(k=24, seed=5)
    center = np.array([0.3, -0.2, 2.4])
    a = flatten(v, faces, center=center, method=method)
    b = flatten(v.copy(), faces.copy(), center=center, method=method)
    np.testing.assert_array_equal(a.uv, b.uv)
    np.testing.assert_array_equal(a.faces, b.faces)
    perm = np.random.default_rng(11).permutation(len(v))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(v))
    c = flatten(v[perm], inv[faces], center=center, method=method)
    assert c.method == a.method
    np.testing.assert_allclose(c.uv[inv], a.uv, atol=1e-9)
    np.testing.assert_allclose(c.u_dir, a.u_dir, atol=1e-9)


def test_zero_area_face_is_tolerated():
    v, faces, _ = flat_sheet(k=10, seed=9)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    a, b = e[np.flatnonzero(counts[inv.ravel()] == 1)[0]]  # a boundary edge a -> b
    v2 = np.vstack([v, 0.5 * (v[a] + v[b])])
    faces2 = np.vstack([faces, [[a, len(v), b]]])  # a sliver of zero area on that edge
    for method in ("conformal", "planar"):
        f = flatten(v2, faces2, center=v.mean(axis=0), method=method)
        assert f.method == method
        np.testing.assert_allclose(pdist(f.uv), pdist(v2), atol=1e-9)
        # Its uv area is zero too: it is reported flipped, but it does not count as a fold.
        assert f.flipped[-1] and not f.flipped[:-1].any()


# --------------------------------------------------------------------------- folds


def test_flipped_faces_detects_a_fold():
    v, faces, _ = flat_sheet(k=16, seed=3)
    uv = planar(v, faces)
    assert not flipped_faces(uv, faces).any()
    mid = np.median(uv[:, 0])
    folded = uv.copy()
    folded[:, 0] = mid - np.abs(uv[:, 0] - mid)  # fold the right half over the left
    flip = flipped_faces(folded, faces)
    right = (uv[faces, 0] > mid).all(axis=1)
    left = (uv[faces, 0] < mid).all(axis=1)
    assert flip[right].all() and not flip[left].any()
    assert right.sum() > 20
    # A face collapsed to a segment counts as flipped; a tiny positive one does not.
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0]])
    tri = np.array([[0, 1, 2], [0, 1, 3]])
    np.testing.assert_array_equal(flipped_faces(line, tri), [True, False])
    assert FLIP_TOL < 1e-6


def test_planar_folds_on_hairpin_and_falls_back_to_conformal():
    v, faces = hairpin()
    p = planar(v, faces)
    assert flipped_faces(p, faces).sum() > len(faces) // 3
    f = flatten(v, faces, center=[0.5, 0.5, 0.5], method="planar")
    assert f.method == "conformal"
    assert not f.flipped.any()
    # Developable: the conformal map unrolls it isometrically.
    np.testing.assert_allclose(_signed_areas(f.uv, faces).sum(), _area3(v, faces).sum(),
                               rtol=1e-9)
    np.testing.assert_allclose(_singular_ratio(v, faces, f.uv), 1.0, atol=1e-6)


def test_a_folded_map_is_never_used(monkeypatch):
    v, faces, _ = flat_sheet(k=10, seed=6)
    center = v.mean(axis=0)
    real = lscm_mod.lscm_uv  # the LSCM with given pins

    def fold(uv):
        uv = uv.copy()
        mid = np.median(uv[:, 0])
        uv[:, 0] = mid - np.abs(uv[:, 0] - mid)
        return uv

    # The conformal map folds: the boundary-first one is used; when that folds too, the planar one.
    monkeypatch.setattr(lscm_mod, "conformal_uv",
                        lambda patch, center, spheres, detail=None: fold(real(patch, lscm_mod.default_pins(patch))))
    e = flatten(v, faces, center=center)
    assert e.method == "boundary-first" and not e.flipped.any()
    monkeypatch.setattr(boundary_first_mod, "boundary_first_uv",
                        lambda patch, center, spheres, detail=None: fold(real(patch, lscm_mod.default_pins(patch))))
    f = flatten(v, faces, center=center)
    assert isinstance(f, Flattening)
    assert f.method == "planar" and not f.flipped.any()
    # Both fold: the mean-value embedding, which cannot fold, is the last resort.
    monkeypatch.setattr(planar_mod, "planar_uv", lambda patch, center, spheres, detail=None: fold(real(patch, (0, 1))))
    g = flatten(v, faces, center=center)
    assert g.method == "mean-value" and not g.flipped.any()
    np.testing.assert_allclose(_signed_areas(g.uv, faces).sum(), _area3(v, faces).sum(),
                               rtol=1e-9)
    # Every map folds: the patch is reported, with the counts.
    monkeypatch.setattr(mean_value_mod, "mean_value_uv",
                        lambda patch, center, spheres, detail=None: fold(real(geometry_mod.patch_geometry(patch.points,
                                                                                             patch.faces), (0, 1))))
    with pytest.raises(ProxygridError, match="folds.*conformal map flips"):
        flatten(v, faces, center=center)


# --------------------------------------------------------------------------- bad input


def test_bad_input_names_the_argument():
    v, faces, _ = flat_sheet(k=6)
    c = v.mean(axis=0)
    bad_faces = faces.copy()
    bad_faces[3, 1] = len(v)
    with pytest.raises(ProxygridError, match="faces"):
        flatten(v, bad_faces, center=c)
    with pytest.raises(ProxygridError, match="faces"):
        lscm(v, bad_faces)
    with pytest.raises(ProxygridError, match="faces"):
        planar(v, -faces)
    nan_v = v.copy()
    nan_v[4, 2] = np.nan
    with pytest.raises(ProxygridError, match="vertices"):
        flatten(nan_v, faces, center=c)
    with pytest.raises(ProxygridError, match="vertices"):
        lscm(nan_v, faces)
    for empty in (np.empty((0, 3), dtype=np.int64), []):
        with pytest.raises(ProxygridError, match="faces.*at least 1 face"):
            flatten(v, empty, center=c)
        with pytest.raises(ProxygridError, match="faces"):
            orient_faces(empty)
    with pytest.raises(ProxygridError, match="faces"):
        planar(v, faces.astype(float))
    with pytest.raises(ProxygridError, match="faces"):
        planar(v, np.array([[0, 1, 1]]))
    with pytest.raises(ProxygridError, match="vertices"):
        planar(v[:, :2], faces)
    with pytest.raises(ProxygridError, match="center"):
        flatten(v, faces, center=[0, 0])
    with pytest.raises(ProxygridError, match="center"):
        flatten(v, faces, center=[0, np.inf, 0])
    with pytest.raises(ProxygridError, match="method"):
        flatten(v, faces, center=c, method="spectral")
    with pytest.raises(ProxygridError, match="u_axis"):
        flatten(v, faces, center=c, u_axis=[0, 0, 0])
    normal = flatten(v, faces, center=c).normal
    with pytest.raises(ProxygridError, match="u_axis"):
        flatten(v, faces, center=c, u_axis=normal)
    with pytest.raises(ProxygridError, match="pin"):
        lscm(v, faces, pin=(0, 0))
    with pytest.raises(ProxygridError, match="pin"):
        lscm(np.vstack([v, [[5.0, 5, 5]]]), faces, pin=(0, len(v)))
    with pytest.raises(ProxygridError, match="uv"):
        flipped_faces(v, faces)


def test_bad_topology_is_reported():
    v, faces = sphere_cap(k=12)
    two_v = np.vstack([v, v + [5.0, 0, 0]])
    two_f = np.concatenate([faces, faces + len(v)])
    with pytest.raises(ProxygridError, match="piece"):
        flatten(two_v, two_f, center=[0, 0, 3.0])
    with pytest.raises(ProxygridError, match="piece"):
        lscm(two_v, two_f)
    mv, mf = moebius()
    with pytest.raises(ProxygridError, match="orientable"):
        flatten(mv, mf, center=[1.0, 0, 0])
    nm_v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1.0]])
    nm_f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(ProxygridError, match="manifold"):
        flatten(nm_v, nm_f, center=[0.5, 0, 0])


# --------------------------------------------------------------------------- the registry


def _string_constants(tree):
    """The str constants of a module that are not docstrings."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    return [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)
            and id(n) not in docs]


def test_flatten_package_names_no_projection_in_a_string():
    package = Path(fl_mod.__file__).parent
    names = set(PROJECTIONS)
    for path in sorted(package.glob("*.py")):
        for node in _string_constants(ast.parse(path.read_text(encoding="utf-8"))):
            assert node.value not in names, f"{path.name}:{node.lineno} {node.value!r}"


def test_every_registered_flattener_maps_a_patch():
    v, faces = sphere_cap(k=16)
    patch = geometry_mod.patch_geometry(v, faces)
    center = np.array([0.0, 0.0, 2.5])
    for name, entry in PROJECTIONS.items():
        uv = entry.flatten_function()(patch, center, None)
        assert uv.shape == (len(v), 2), name
        assert (_signed_areas(uv, faces) > 0).all(), name


def test_method_names_and_order_come_from_the_registry(monkeypatch):
    v, faces, _ = flat_sheet(k=8, seed=2)
    selectable = tuple(n for n, p in PROJECTIONS.items() if p.selectable)
    with pytest.raises(ProxygridError, match="method") as info:
        flatten(v, faces, center=v.mean(axis=0), method="spectral")
    assert str(info.value) == f"method: expected one of {selectable}, got 'spectral'"
    # a map that does not apply (None) hands over to the next one in the registry's order
    monkeypatch.setattr(lscm_mod, "conformal_uv", lambda patch, center, spheres, detail=None: None)
    f = flatten(v, faces, center=v.mean(axis=0))
    assert f.method == flatten_order("conformal")[1].name == "boundary-first" and not f.flipped.any()


def _strip(n=40):
    """A strip of 2 x n triangles: (n + 1) x 2 vertices, flat in 3D along x."""
    x = np.arange(n + 1, dtype=float)
    v = np.vstack([np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]),
                   np.column_stack([x, np.ones_like(x), np.zeros_like(x)])])
    i = np.arange(n)
    a, b, c, d = i, i + 1, n + 1 + i + 1, n + 1 + i
    return v, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def _coiled(v, n, turns=1.3):
    """uv of the strip wound round a circle more than once: every face the right way up, yet the
    strip's ends lie over each other."""
    t = v[:, 0] / n * 2 * np.pi * turns
    r = 5.0 + v[:, 1] * 0.8
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def test_a_map_whose_border_crosses_itself_is_not_one_to_one():
    v, f = _strip()
    coiled = _coiled(v, 40)
    flips = flipped_faces(coiled, f)
    assert flips.all() or not flips.any()  # every face one way up: locally one-to-one
    assert geometry_mod.border_crossings(coiled, f) > 0
    assert geometry_mod.border_crossings(v[:, :2], f) == 0
    assert geometry_mod.border_crossings(_coiled(v, 40, turns=0.8), f) == 0


def test_an_overlapping_map_is_refused_like_a_fold(monkeypatch):
    v, f = _strip()
    monkeypatch.setattr(lscm_mod, "conformal_uv", lambda patch, center, spheres, detail=None: _coiled(patch.points, 40))
    out = flatten(v, f, center=v.mean(axis=0))
    assert out.method == flatten_order("conformal")[1].name and geometry_mod.border_crossings(out.uv, f) == 0
    for name in ("boundary_first_uv", "planar_uv"):
        mod = boundary_first_mod if name.startswith("boundary") else planar_mod
        monkeypatch.setattr(mod, name, lambda patch, center, spheres, detail=None: _coiled(patch.points, 40))
    monkeypatch.setattr(mean_value_mod, "mean_value_uv",
                        lambda patch, center, spheres, detail=None: _coiled(patch.points, 40))
    with pytest.raises(ProxygridError, match="conformal map overlaps itself"):
        flatten(v, f, center=v.mean(axis=0))
