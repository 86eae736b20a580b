"""Tests for proxygrid.flatten: orientation, the conformal and planar maps, placement, folds."""

import numpy as np
import pytest
from scipy.spatial import Delaunay
from scipy.spatial.distance import pdist

import proxygrid.flatten as fl_mod
from proxygrid._errors import ProxygridError
from proxygrid.flatten import (
    FLIP_TOL,
    Flattening,
    flatten,
    flipped_faces,
    lscm,
    orient_faces,
    planar,
)

# --------------------------------------------------------------------------- meshes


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
    real = fl_mod._lscm_local

    def fold(uv):
        uv = uv.copy()
        mid = np.median(uv[:, 0])
        uv[:, 0] = mid - np.abs(uv[:, 0] - mid)
        return uv

    # The conformal map folds: the planar one is used.
    monkeypatch.setattr(fl_mod, "_lscm_local", lambda patch, pins: fold(real(patch, pins)))
    f = flatten(v, faces, center=center)
    assert isinstance(f, Flattening)
    assert f.method == "planar" and not f.flipped.any()
    # Both fold: the mean-value embedding, which cannot fold, is the last resort.
    monkeypatch.setattr(fl_mod, "_planar_local", lambda patch: fold(real(patch, (0, 1))))
    g = flatten(v, faces, center=center)
    assert g.method == "mean-value" and not g.flipped.any()
    np.testing.assert_allclose(_signed_areas(g.uv, faces).sum(), _area3(v, faces).sum(),
                               rtol=1e-9)
    # Every map folds: the patch is reported, with the counts.
    monkeypatch.setattr(fl_mod, "mean_value_embedding",
                        lambda points, faces, center: fold(real(fl_mod._patch(points, faces),
                                                                (0, 1))))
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
