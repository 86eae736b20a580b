"""transfer.locate_points, sample_matrix and interpolate: mesh vertices -> (u, v) points."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import ConvexHull, Delaunay

import transfer.locate as locate_module
from transfer import Location, TransferError, interpolate, locate_points, sample_matrix
from transfer._tolerances import BARY_TOL


def random_mesh(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Delaunay triangulation of n random points in [0, 2] x [-1, 0.5] (test-only)."""
    rng = np.random.default_rng(seed)
    verts = np.array([0.0, -1.0]) + rng.random((n, 2)) * np.array([2.0, 1.5])
    return verts, Delaunay(verts).simplices.astype(np.int64)


def lattice_mesh(nu: int, nv: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A regular lattice of nu x nv vertices on [0, 1]^2, two triangles per cell, shuffled."""
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    verts = np.column_stack([u.ravel(), v.ravel()])
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate(
        [np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
         np.column_stack([a.ravel(), c.ravel(), d.ravel()])]
    )
    return verts, np.random.default_rng(seed).permutation(faces)


def reconstruct(loc: Location, verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return np.einsum("pk,pkd->pd", loc.bary[loc.inside], verts[faces[loc.face[loc.inside]]])


def outside_hull(points: np.ndarray, verts: np.ndarray, margin: float) -> np.ndarray:
    eq = ConvexHull(verts).equations
    return (points @ eq[:, :2].T + eq[:, 2]).max(axis=1) > margin


def check_location(loc: Location, points: np.ndarray, verts, faces) -> None:
    """Shapes, dtypes and the invariants of a Location."""
    p = points.shape[0]
    assert loc.face.shape == (p,) and loc.face.dtype == np.int64
    assert loc.bary.shape == (p, 3) and loc.bary.dtype == np.float64
    assert loc.inside.shape == (p,) and loc.inside.dtype == bool
    assert np.all(loc.face[~loc.inside] == -1) and np.all(loc.bary[~loc.inside] == 0.0)
    assert np.all(loc.face[loc.inside] >= 0)
    if loc.inside.any():
        np.testing.assert_allclose(loc.bary[loc.inside].sum(axis=1), 1.0, rtol=0, atol=1e-13)
        assert loc.bary[loc.inside].min() >= -BARY_TOL
        np.testing.assert_allclose(
            reconstruct(loc, verts, faces), points[loc.inside], rtol=0, atol=1e-12
        )


def test_random_triangulation_inside_found_and_reconstructed():
    verts, faces = random_mesh(500, seed=0)
    rng = np.random.default_rng(1)
    points = np.array([-0.2, -1.2]) + rng.random((5000, 2)) * np.array([2.4, 1.9])
    loc = locate_points(points, verts, faces)
    check_location(loc, points, verts, faces)
    tri = Delaunay(verts)
    ref = tri.find_simplex(points)
    assert np.all(loc.inside[ref >= 0])  # every point scipy places in the hull is found
    # Well inside a triangle, the triangle is the one scipy finds.
    deep = ref >= 0
    deep[deep] = loc.bary[deep].min(axis=1) > 1e-9
    assert deep.sum() > 3000
    assert np.array_equal(loc.face[deep], ref[deep])
    # Points clearly outside the hull are not inside; points clearly inside are.
    out = outside_hull(points, verts, 1e-9)
    assert out.sum() > 500
    assert not loc.inside[out].any()
    assert loc.inside[~outside_hull(points, verts, -1e-9)].all()


def test_vertices_edges_and_boundary_points_are_inside():
    verts, faces = random_mesh(300, seed=2)
    edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    mids = verts[edges].mean(axis=1)  # midpoints of every edge, the hull's included
    points = np.concatenate([verts, mids])
    loc = locate_points(points, verts, faces)
    assert loc.inside.all()
    check_location(loc, points, verts, faces)
    # At a vertex, the weight on that vertex is 1 (the other two 0, up to round-off).
    at_vertex = loc.bary[:300][faces[loc.face[:300]] == np.arange(300)[:, None]]
    np.testing.assert_allclose(at_vertex, 1.0, rtol=0, atol=1e-12)


def test_sample_matrix_reproduces_linear_fields():
    verts, faces = random_mesh(400, seed=3)
    rng = np.random.default_rng(4)
    points = np.array([-0.1, -1.1]) + rng.random((3000, 2)) * np.array([2.2, 1.7])
    s, inside = sample_matrix(points, verts, faces)
    assert isinstance(s, sp.csr_matrix) and s.shape == (3000, 400)
    assert np.array_equal(inside, locate_points(points, verts, faces).inside)
    assert inside.sum() > 2000 and (~inside).sum() > 200
    rows = s.getnnz(axis=1)
    assert np.all(rows[~inside] == 0) and np.all((rows[inside] >= 1) & (rows[inside] <= 3))
    np.testing.assert_allclose(np.asarray(s.sum(axis=1)).ravel()[inside], 1.0, atol=1e-13)
    for a, b, c in rng.normal(size=(4, 3)) * 10:
        f = a + b * verts[:, 0] + c * verts[:, 1]
        g = a + b * points[:, 0] + c * points[:, 1]
        np.testing.assert_allclose((s @ f)[inside], g[inside], rtol=0, atol=1e-12)
        assert np.all((s @ f)[~inside] == 0.0)


def test_sample_matrix_at_vertices_is_identity():
    verts, faces = lattice_mesh(9, 7, seed=5)
    s, inside = sample_matrix(verts, verts, faces)
    assert inside.all()
    s = s.tocsr()
    s.data[np.abs(s.data) < 1e-14] = 0.0
    s.eliminate_zeros()
    assert abs(s - sp.identity(verts.shape[0])).max() < 1e-14


def test_interpolate_scalar_and_vector_fields():
    verts, faces = random_mesh(300, seed=6)
    rng = np.random.default_rng(7)
    points = np.array([-0.1, -1.1]) + rng.random((1000, 2)) * np.array([2.2, 1.7])
    loc = locate_points(points, verts, faces)
    coef = rng.normal(size=(3, 3))
    values = coef[:, 0] + verts @ coef[:, 1:].T  # (n, 3), linear in u, v
    expected = coef[:, 0] + points @ coef[:, 1:].T
    out = interpolate(values, loc, faces)
    assert out.shape == (1000, 3)
    np.testing.assert_allclose(out[loc.inside], expected[loc.inside], rtol=0, atol=1e-12)
    assert np.isnan(out[~loc.inside]).all() and (~loc.inside).any()
    scalar = interpolate(values[:, 0], loc, faces)
    assert scalar.shape == (1000,)
    np.testing.assert_array_equal(scalar, out[:, 0])
    s, _ = sample_matrix(points, verts, faces)
    np.testing.assert_allclose((s @ values)[loc.inside], out[loc.inside], rtol=0, atol=1e-13)


def test_mesh_with_a_hole():
    verts, faces = random_mesh(800, seed=8)
    centroid = verts[faces].mean(axis=1)
    removed = np.linalg.norm(centroid - [1.0, -0.25], axis=1) < 0.3
    assert removed.sum() > 20
    kept = faces[~removed]
    rng = np.random.default_rng(9)

    def in_triangles(tris: np.ndarray, k: int) -> np.ndarray:
        lam = rng.dirichlet([1.0, 1.0, 1.0], size=(len(tris), k))
        lam = 0.01 + 0.97 * lam  # stay well away from the edges
        return np.einsum("tkc,tcd->tkd", lam, verts[tris]).reshape(-1, 2)

    in_hole = in_triangles(faces[removed], 5)
    in_mesh = in_triangles(kept, 2)
    loc_hole = locate_points(in_hole, verts, kept)
    assert not loc_hole.inside.any()
    assert np.all(loc_hole.face == -1)
    loc_mesh = locate_points(in_mesh, verts, kept)
    assert loc_mesh.inside.all()
    assert np.array_equal(loc_mesh.face, np.repeat(np.arange(len(kept)), 2))
    check_location(loc_mesh, in_mesh, verts, kept)
    s, inside = sample_matrix(in_hole, verts, kept)
    assert s.nnz == 0 and not inside.any()


def test_degenerate_triangles_are_skipped():
    verts, faces = random_mesh(200, seed=10)
    # Extra vertices: three collinear points, and a copy of vertex 0.
    extra = np.array([[0.2, -0.5], [0.5, -0.5], [0.9, -0.5], verts[0]])
    verts2 = np.concatenate([verts, extra])
    n = len(verts)
    degenerate = np.array(
        [[n, n + 1, n + 2], [5, 5, 7], [3, 3, 3], [0, n + 3, 9], [n + 2, n, n + 1]]
    )
    faces2 = np.concatenate([degenerate, faces])
    rng = np.random.default_rng(11)
    points = np.concatenate(
        [rng.random((2000, 2)) * np.array([2.0, 1.5]) + np.array([0.0, -1.0]), extra, verts[[5, 3]]]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide-by-zero or invalid-value warnings
        loc2 = locate_points(points, verts2, faces2)
        only_degenerate = locate_points(points, verts2, degenerate)
    loc = locate_points(points, verts2, faces)
    assert np.array_equal(loc2.inside, loc.inside)
    assert np.array_equal(loc2.face[loc2.inside], loc.face[loc.inside] + len(degenerate))
    np.testing.assert_array_equal(loc2.bary, loc.bary)
    assert loc2.inside[-6:].all()  # points on the degenerate faces lie in real ones
    check_location(loc2, points, verts2, faces2)
    assert not only_degenerate.inside.any()


def test_either_winding():
    verts, faces = random_mesh(300, seed=12)
    flipped = faces.copy()
    flipped[::2] = flipped[::2, ::-1]
    rng = np.random.default_rng(13)
    points = rng.random((2000, 2)) * np.array([2.0, 1.5]) + np.array([0.0, -1.0])
    loc = locate_points(points, verts, faces)
    loc_f = locate_points(points, verts, flipped)
    assert np.array_equal(loc.inside, loc_f.inside) and np.array_equal(loc.face, loc_f.face)
    check_location(loc_f, points, verts, flipped)


def test_chunking_gives_the_same_result(monkeypatch):
    verts, faces = random_mesh(300, seed=14)
    rng = np.random.default_rng(15)
    points = rng.random((3000, 2)) * np.array([2.2, 1.7]) + np.array([-0.1, -1.1])
    ref = locate_points(points, verts, faces)
    monkeypatch.setattr(locate_module, "_PAIRS_PER_CHUNK", 7)
    small = locate_points(points, verts, faces)
    for a, b in zip(ref, small, strict=True):
        np.testing.assert_array_equal(a, b)


def brute_force(points: np.ndarray, verts: np.ndarray, faces: np.ndarray):
    """(inside, face with the largest smallest barycentric coordinate) over all pairs."""
    a, b, c = (verts[faces[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    den = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    d = points[:, None, :] - a[None]
    l1 = (d[..., 0] * e2[:, 1] - d[..., 1] * e2[:, 0]) / den
    l2 = (d[..., 1] * e1[:, 0] - d[..., 0] * e1[:, 1]) / den
    low = np.minimum(np.minimum(1 - l1 - l2, l1), l2)
    return low.max(axis=1) >= -BARY_TOL, low.argmax(axis=1), np.sort(low, axis=1)


def spy_buckets(monkeypatch) -> list:
    """Record (entries, boxes, bucket size) of every bucket grid locate_points builds."""
    seen = []
    original = locate_module._Buckets.__init__

    def spy(self, lo_b, hi_b, lo, hi):
        original(self, lo_b, hi_b, lo, hi)
        seen.append((len(self.boxes), len(lo_b), self.size, hi - lo))

    monkeypatch.setattr(locate_module._Buckets, "__init__", spy)
    return seen


@pytest.mark.parametrize("spread", [False, True])
def test_small_triangles_next_to_huge_ones(monkeypatch, spread):
    # A detailed region next to a few huge faces (a model on a two-triangle ground plane). The
    # points cover the detail only (the buckets follow the points, not the huge faces), or are
    # spread evenly over everything.
    rng = np.random.default_rng(16)
    detail = 2.0 * rng.random((4000, 2))
    far = np.array([[-10.0, -10.0], [10.0, -10.0], [0.0, 10.0], [10.0, 10.0], [-10.0, 10.0]])
    verts = np.concatenate([detail, far])
    faces = Delaunay(verts).simplices  # its hull is the square [-10, 10]^2
    points = 20 * rng.random((40000, 2)) - 10 if spread else 2.0 * rng.random((4000, 2))
    seen = spy_buckets(monkeypatch)
    loc = locate_points(points, verts, faces)
    entries, boxes, _, extent = seen[0]
    assert entries <= locate_module._ENTRIES_PER_TRIANGLE * boxes
    assert extent.max() <= (20.0 if spread else 2.0)
    assert loc.inside.all()
    check_location(loc, points, verts, faces)  # the face found holds the point


def test_fan_of_long_triangles_coarsens_buckets(monkeypatch):
    # Every triangle of a fan spans from the centre to the rim: boxes overlap many buckets.
    k = 1500
    angle = np.linspace(0, 2 * np.pi, k, endpoint=False)
    verts = np.concatenate([[[0.0, 0.0]], np.column_stack([np.cos(angle), np.sin(angle)])])
    rim = 1 + np.arange(k)
    faces = np.column_stack([np.zeros(k, dtype=np.int64), rim, 1 + rim % k])
    rng = np.random.default_rng(17)
    points = 2.2 * rng.random((1500, 2)) - 1.1
    seen = spy_buckets(monkeypatch)
    loc = locate_points(points, verts, faces)
    entries, boxes, size, extent = seen[0]
    assert size > np.sqrt(extent[0] * extent[1] / boxes)  # coarsened from one box per bucket
    assert entries <= locate_module._ENTRIES_PER_TRIANGLE * boxes
    inside, best, low = brute_force(points, verts, faces)
    assert np.array_equal(loc.inside, inside)
    clear = inside & (low[:, -1] - low[:, -2] > 1e-9)  # a unique best face
    assert np.array_equal(loc.face[clear], best[clear])
    check_location(loc, points, verts, faces)


def test_lattice_vertices_lie_in_a_face_that_holds_them():
    verts, faces = lattice_mesh(11, 11, seed=17)
    loc = locate_points(verts, verts, faces)  # each vertex is shared by up to six triangles
    assert loc.inside.all()
    corner = faces[loc.face] == np.arange(len(verts))[:, None]
    assert np.all(corner.sum(axis=1) == 1)  # the face found has the vertex as a corner
    np.testing.assert_allclose(loc.bary[corner], 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("order", [[0, 1], [1, 0]])
def test_exact_tie_on_a_shared_edge_goes_to_the_lowest_face(order):
    verts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])[order]
    points = np.array([[0.5, 0.5], [0.25, 0.25], [0.75, 0.25], [0.25, 0.75]])
    loc = locate_points(points, verts, faces)
    lower = 0 if order == [0, 1] else 1  # index of the face (0, 1, 2) below the diagonal
    assert loc.face.tolist() == [0, 0, lower, 1 - lower]
    np.testing.assert_array_equal(loc.bary[0][faces[0] == 2], [0.5])


def test_empty_inputs():
    verts, faces = random_mesh(20, seed=18)
    loc = locate_points(np.zeros((0, 2)), verts, faces)
    assert loc.face.shape == (0,) and loc.bary.shape == (0, 3) and loc.inside.shape == (0,)
    loc = locate_points(np.ones((4, 2)), verts, np.zeros((0, 3), dtype=np.int64))
    assert not loc.inside.any() and np.all(loc.face == -1)
    s, inside = sample_matrix(np.ones((4, 2)), verts, np.zeros((0, 3), dtype=np.int64))
    assert s.shape == (4, 20) and s.nnz == 0 and not inside.any()


def test_bad_input_raises():
    verts, faces = random_mesh(20, seed=19)
    pts = np.zeros((3, 2))
    with pytest.raises(TransferError, match=r"points:.*finite.*1 of 3.*index 1"):
        locate_points(np.array([[0, 0], [np.nan, 0], [1, 1]]), verts, faces)
    with pytest.raises(TransferError, match=r"vertices_uv:.*\(n, 2\).*\(20, 3\)"):
        locate_points(pts, np.zeros((20, 3)), faces)
    bad_verts = verts.copy()
    bad_verts[4] = np.inf
    with pytest.raises(TransferError, match="vertices_uv:.*finite"):
        sample_matrix(pts, bad_verts, faces)
    with pytest.raises(TransferError, match=r"faces:.*\[0, 20\).*index 2"):
        bad = faces.copy()
        bad[2, 1] = 20
        locate_points(pts, verts, bad)
    with pytest.raises(TransferError, match="faces:.*int.*float64"):
        locate_points(pts, verts, faces.astype(float))
    with pytest.raises(TransferError, match=r"faces:.*\(m, 3\)"):
        locate_points(pts, verts, faces[:, :2])
    loc = locate_points(pts, verts, faces)
    with pytest.raises(TransferError, match="values:"):
        interpolate(np.zeros((20, 2, 2)), loc, faces)
    with pytest.raises(TransferError, match=r"faces:.*\[0, 10\)"):
        interpolate(np.zeros(10), loc, faces)
    with pytest.raises(TransferError, match="location:.*Location"):
        interpolate(np.zeros(20), (loc.face, loc.bary, loc.inside), faces)
    with pytest.raises(TransferError, match="location:.*shapes"):
        interpolate(np.zeros(20), Location(loc.face, loc.bary[:2], loc.inside), faces)
    inside_all = Location(np.full(3, len(faces)), loc.bary, np.ones(3, dtype=bool))
    with pytest.raises(TransferError, match="location:.*face indices"):
        interpolate(np.zeros(20), inside_all, faces)


def test_100k_points_200k_triangles():
    verts, faces = lattice_mesh(317, 317, seed=20)  # 199,712 triangles
    rng = np.random.default_rng(21)
    points = rng.random((100_000, 2)) * 1.02 - 0.01
    locate_points(points[:1000], verts, faces)  # warm up
    loc = locate_points(points, verts, faces)
    inside_box = ((points >= 0) & (points <= 1)).all(axis=1)
    assert np.array_equal(loc.inside, inside_box)
    np.testing.assert_allclose(reconstruct(loc, verts, faces), points[loc.inside], atol=1e-12)
    # Measured ~0.2 s on 2 cores (a benchmark figure, not asserted: the bucket test above checks
    # that no query falls back to brute force).
