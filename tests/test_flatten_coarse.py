"""The conformal map at the grid's scale (issue 16, `proxygrid.pipeline.flatten.coarse`): on a mesh much finer
than the grid the LSCM is solved over maps bilinear on a lattice of the grid's scale, with the fine
mesh's own energy; the full LSCM wherever no one-to-one provisional map exists."""

import importlib

import numpy as np
import pytest

import proxygrid as pg
from proxygrid._errors import ProxygridError
from proxygrid._tolerances import COARSE_CONE, COARSE_EDGES, COARSE_LATTICE
from proxygrid.pipeline.flatten import coarse, flatten
from proxygrid.pipeline.flatten.geometry import flipped, patch_geometry, signed_areas

lscm_mod = importlib.import_module("proxygrid.pipeline.flatten.lscm")


def jittered_sheet(n, seed=0, jitter=0.15):
    """An n x n lattice on [-1, 1]^2, its inner points moved by up to ``jitter`` of a cell."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel()])
    inner = (np.abs(p) < 1.0).all(axis=1)
    rng = np.random.default_rng(seed)
    p[inner] += rng.uniform(-jitter, jitter, (inner.sum(), 2)) * (2.0 / (n - 1))
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return np.column_stack([p, np.zeros(len(p))]), faces


def on_sphere(v, radius):
    """The sheet's points lifted onto a sphere of ``radius`` tangent to z = 0 at the origin, keeping
    their geodesic distance and direction from it."""
    r = np.linalg.norm(v[:, :2], axis=1)
    theta = r / radius
    scale = np.divide(radius * np.sin(theta), r, out=np.ones_like(r), where=r > 0)
    return np.column_stack([v[:, :2] * scale[:, None], radius * (np.cos(theta) - 1.0)])


def aligned_gap(a, b, where=None):
    """max |a - (s b + t)| over the vertices (those ``where``) for the best complex similarity (s, t)
    fitted to them by least squares."""
    where = np.ones(len(a), dtype=bool) if where is None else where
    za, zb = a[where, 0] + 1j * a[where, 1], b[where, 0] + 1j * b[where, 1]
    basis = np.column_stack([zb, np.ones_like(zb)])
    coef = np.linalg.lstsq(basis, za, rcond=None)[0]
    return float(np.abs(basis @ coef - za).max())


class Spy:
    """Counts the lattice maps made and the size of their systems."""

    def __init__(self, monkeypatch):
        self.sizes, self.made = [], 0
        real_weights, real_solve = coarse.bilinear_weights, coarse.coarse_solve

        def weights(u0, spacing):
            p = real_weights(u0, spacing)
            self.sizes.append(p.shape[1])
            return p

        def solve(*args):
            z = real_solve(*args)
            self.made += z is not None
            return z

        monkeypatch.setattr(coarse, "bilinear_weights", weights)
        monkeypatch.setattr(coarse, "coarse_solve", solve)


def full_and_coarse(v, f, detail, center=None):
    center = np.zeros(3) if center is None else center
    patch = patch_geometry(v, f)
    pins = lscm_mod.default_pins(patch)
    return patch, lscm_mod.lscm_uv(patch, pins), lscm_mod.lscm_uv(patch, pins, detail, center)


def test_a_flat_sheet_is_mapped_exactly(monkeypatch):
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(161)
    patch, full, fast = full_and_coarse(v, f, detail=0.04)
    assert spy.made == 1
    # a plane's conformal map is a similarity, which the lattice holds exactly
    assert aligned_gap(full, fast) < 1e-8  # round-off of the full system's solve, on a sheet 2 across
    assert aligned_gap(v[:, :2], fast) < 1e-8


@pytest.mark.parametrize(("radius", "tol"), [(3.0, 0.03), (1.2, 0.15)])
def test_on_a_curved_cap_the_map_is_the_full_one_at_the_grid_scale(monkeypatch, radius, tol):
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(161, seed=1)
    inner = np.abs(v[:, :2]).max(axis=1) < 0.8  # the map's free border differs most at the corners
    v = on_sphere(v, radius)  # a square cap 54 or 134 degrees across its corners
    detail = 2.0 / 62
    patch, full, fast = full_and_coarse(v, f, detail)
    assert spy.made == 1
    gap = aligned_gap(full, fast, inner)
    print(f"sphere radius {radius}: lattice map vs full LSCM inside, max gap {gap / detail:.4f} grid spacings")
    assert gap < tol * detail
    assert not flipped(signed_areas(fast, patch.faces)).any()


def test_the_system_is_the_grid_s_size_whatever_the_mesh(monkeypatch):
    spy = Spy(monkeypatch)
    detail = 2.0 / 62
    for n in (161, 321):
        v, f = jittered_sheet(n, seed=2)
        patch = patch_geometry(on_sphere(v, 2.0), f)
        lscm_mod.lscm_uv(patch, lscm_mod.default_pins(patch), detail, np.zeros(3))
    (coarser, finer) = spy.sizes
    print("lattice unknowns at 26k and 103k vertices:", spy.sizes)
    assert spy.made == 2 and abs(finer - coarser) <= 0.05 * coarser
    assert finer < 0.02 * 321**2


def test_a_mesh_not_much_finer_than_the_grid_is_solved_at_every_vertex(monkeypatch):
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(41)
    edge = 2.0 / 40
    detail = 0.99 * COARSE_EDGES * edge / COARSE_LATTICE  # just short of the threshold
    patch, full, same = full_and_coarse(v, f, detail)
    assert spy.sizes == [] and spy.made == 0
    np.testing.assert_array_equal(full, same)


def s_fold(n=120, m=40):
    """An S-shaped sheet (a wave that curls over itself, extruded): neither a graph over any plane
    nor seen once from any point, so no provisional map is one-to-one."""
    s = np.linspace(-1.0, 1.0, n)
    t = 2.6 * np.pi * s
    cx, cz = np.sin(t) * 0.35, -np.cos(t) * 0.35 * np.sign(s)
    cx = cx + 0.9 * s
    y = np.linspace(-0.6, 0.6, m)
    x3 = np.repeat(cx, m)
    z3 = np.repeat(cz, m)
    y3 = np.tile(y, n)
    idx = np.arange(n * m).reshape(n, m)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return np.column_stack([x3, y3, z3]), faces


def test_where_no_provisional_map_is_one_to_one_the_full_lscm_is_used(monkeypatch):
    spy = Spy(monkeypatch)
    v, f = s_fold()
    patch = patch_geometry(v, f)
    assert coarse.provisional_map(patch, v[len(v) // 2]) is None
    patch, full, same = full_and_coarse(v, f, detail=0.2, center=v[len(v) // 2])
    assert spy.made == 0
    np.testing.assert_array_equal(full, same)


def test_a_deform_on_a_dense_cap_matches_the_full_map(monkeypatch):
    v, f = jittered_sheet(201, seed=3)
    mesh = pg.load_mesh((on_sphere(v, 1.5), f))
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 0.25, 0.8)
    spy = Spy(monkeypatch)
    fast = pg.deform(mesh, [force], resolution=65) - mesh.vertices
    assert spy.made == 1
    monkeypatch.setattr(coarse, "worth_it", lambda patch, detail: False)
    full = pg.deform(mesh, [force], resolution=65) - mesh.vertices
    peak = np.abs(full).max()
    gap = np.abs(fast - full).max() / peak
    print(f"dense cap: deform with the lattice map vs the full map, max gap {gap:.4f} of the peak")
    assert gap < 0.01


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_detail_is_named(bad):
    v, f = jittered_sheet(9)
    with pytest.raises(ProxygridError, match="detail: expected a positive length"):
        flatten(v, f, center=[0, 0, 0], detail=bad)


def test_a_cone_point_sends_the_patch_to_the_full_lscm(monkeypatch):
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(161)
    patch = patch_geometry(v, f)
    assert coarse._largest_cone(patch, patch.border) < 1e-12  # flat: no defect anywhere
    tip = int(np.argmin(np.linalg.norm(v[:, :2] - [0.3, 0.2], axis=1)))
    v[tip, 2] = 0.02  # one vertex lifted 1.6 edge lengths: a cone point
    patch, full, same = full_and_coarse(v, f, detail=0.04)
    assert coarse._largest_cone(patch, patch.border) > COARSE_CONE
    assert spy.made == 0 and spy.sizes == []
    np.testing.assert_array_equal(full, same)


def test_a_patch_with_a_hole_is_solved_at_every_vertex(monkeypatch):
    # a hole's border moves on its own in the full map, which no lattice map follows
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(161)
    centroids = v[f].mean(axis=1)
    f = f[np.linalg.norm(centroids[:, :2] - [0.2, -0.1], axis=1) > 0.15]
    patch = patch_geometry(v, f)
    assert not coarse.worth_it(patch, 0.04)
    patch, full, same = full_and_coarse(v, f, detail=0.04)
    assert spy.made == 0 and spy.sizes == []
    np.testing.assert_array_equal(full, same)


def test_a_lattice_map_far_from_conformal_gives_way_to_the_full_lscm(monkeypatch):
    spy = Spy(monkeypatch)
    v, f = jittered_sheet(161, seed=4)
    v = on_sphere(v, 1.2)
    patch, full, _ = full_and_coarse(v, f, 2.0 / 62)
    assert spy.made == 1  # made and kept at the default threshold
    monkeypatch.setattr(coarse, "COARSE_ENERGY", 1e-12)  # now no lattice map is conformal enough
    same = lscm_mod.lscm_uv(patch, lscm_mod.default_pins(patch), 2.0 / 62, np.zeros(3))
    assert spy.made == 2
    np.testing.assert_array_equal(full, same)
