"""Property-based tests (hypothesis): the transfer map, the solver's algebra, region selection.

Each property holds for every input the strategies draw; examples are few (``EXAMPLES``) and the
deadline is off, so the file runs in seconds. A failure prints the smallest counterexample found.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import transfer
from proxygrid.pipeline.select import PreparedMesh, Sphere, select_pieces, vertices_in_spheres
from solver import Coefficients, Stepper, assemble, static_solve

EXAMPLES = 40
fast = settings(max_examples=EXAMPLES, deadline=None, derandomize=True)

seeds = st.integers(min_value=0, max_value=2**32 - 1)


# ----------------------------------------------------------------------------------------------
# transfer: W from grid nodes to points


@st.composite
def grids(draw):
    m = draw(st.integers(2, 12))
    n = draw(st.integers(2, 12))
    h = draw(st.floats(1e-4, 1e3))
    scale = draw(st.sampled_from([0.0, 1.0, 1e3]))
    origin = (draw(st.floats(-1.0, 1.0)) * scale * h * max(m, n), draw(st.floats(-1.0, 1.0)) * scale * h * max(m, n))
    return transfer.Grid(origin=origin, h=h, shape=(m, n))


def points_in(grid, rng, count):
    lo, hi = grid.origin, grid.far_corner
    pts = lo + rng.random((count, 2)) * (hi - lo)
    # some on the rectangle's edges and corners
    pts[: count // 4, 0] = rng.choice([lo[0], hi[0]], size=count // 4)
    return pts


@fast
@given(grids(), seeds)
def test_rows_of_w_are_convex_weights_summing_to_one(grid, seed):
    pts = points_in(grid, np.random.default_rng(seed), 50)
    w = transfer.barycentric_matrix(pts, grid)
    assert w.shape == (50, grid.size)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, rtol=0, atol=1e-12)
    assert w.data.min() >= 0.0 and w.data.max() <= 1.0
    assert np.diff(w.indptr).max() <= 3


@fast
@given(grids(), seeds, st.tuples(*[st.floats(-1e3, 1e3)] * 3))
def test_w_is_exact_on_linear_fields(grid, seed, abc):
    a, b, c = abc
    pts = points_in(grid, np.random.default_rng(seed), 50)
    nodes = grid.node_uv().reshape(-1, 2)
    field = a + b * nodes[:, 0] + c * nodes[:, 1]
    values = transfer.barycentric_matrix(pts, grid) @ field
    exact = a + b * pts[:, 0] + c * pts[:, 1]
    size = abs(a) + (abs(b) + abs(c)) * grid.scale
    np.testing.assert_allclose(values, exact, rtol=0, atol=1e-12 * max(size, 1e-300))


@fast
@given(grids(), seeds)
def test_grid_nodes_are_reproduced_exactly(grid, seed):
    rng = np.random.default_rng(seed)
    nodes = grid.node_uv().reshape(-1, 2)
    pick = rng.permutation(grid.size)[: min(grid.size, 30)]
    w = transfer.barycentric_matrix(nodes[pick], grid)
    field = rng.normal(size=grid.size)
    assert np.array_equal(w @ field, field[pick])  # bit for bit: weight exactly 1 on the node
    assert np.array_equal(w.indices, pick) and np.all(w.data == 1.0)


# ----------------------------------------------------------------------------------------------
# solver: linearity, superposition, symmetry, slopes through the ring


@st.composite
def plates(draw):
    """A grid (M, N), spacing, coefficients (c anywhere in its valid range) and an active mask."""
    m = draw(st.integers(3, 12))
    n = draw(st.integers(3, 12))
    h = 10.0 ** draw(st.floats(-2, 1))
    b = 10.0 ** draw(st.floats(-3, 3))
    d = 10.0 ** draw(st.floats(-3, 3))
    limit = 2.0 * math.sqrt(b * d)
    c = draw(st.floats(-0.999, 2.0)) * limit
    seed = draw(seeds)
    rng = np.random.default_rng(seed)
    mask = np.zeros((m, n), dtype=bool)
    mask[1:-1, 1:-1] = rng.random((m - 2, n - 2)) < draw(st.floats(0.3, 1.0))
    if not mask.any():
        mask[m // 2, n // 2] = True
    return (m, n), h, Coefficients(b=b, c=c, d=d), mask, rng


@fast
@given(plates(), st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))
def test_static_solve_is_linear_and_superposes(plate, alpha, beta):
    shape, h, coef, mask, rng = plate
    f1, f2 = rng.normal(size=shape + (3,)), rng.normal(size=shape + (3,))
    q1 = static_solve(f1, h, coef, active=mask)
    q2 = static_solve(f2, h, coef, active=mask)
    q = static_solve(alpha * f1 + beta * f2, h, coef, active=mask)
    size = np.abs(alpha * q1).max() + np.abs(beta * q2).max()
    np.testing.assert_allclose(q, alpha * q1 + beta * q2, rtol=0, atol=1e-9 * max(size, 1e-300))
    assert not q[~mask].any()


@fast
@given(plates(), st.tuples(*[st.floats(-10, 10)] * 4), st.floats(-100, 100))
def test_slopes_superpose_with_the_load(plate, slopes, alpha):
    shape, h, coef, mask, rng = plate
    normal = rng.normal(size=3)
    f = rng.normal(size=shape + (3,))
    both = static_solve(f, h, coef, slopes, normal, mask)
    load_only = static_solve(f, h, coef, active=mask)
    slope_only = static_solve(np.zeros(shape + (3,)), h, coef, slopes, normal, mask)
    scaled = static_solve(np.zeros(shape + (3,)), h, coef, tuple(alpha * s for s in slopes), normal, mask)
    size = np.abs(load_only).max() + np.abs(slope_only).max()
    np.testing.assert_allclose(both, load_only + slope_only, rtol=0, atol=1e-9 * size)
    np.testing.assert_allclose(scaled, alpha * slope_only, rtol=0, atol=1e-9 * max(abs(alpha), 1) * size)


@fast
@given(plates())
def test_the_plain_operator_is_symmetric_positive_definite(plate):
    shape, h, coef, mask, _ = plate
    k = assemble(shape, h, coef, mask).K
    scale = abs(k).max()
    assert abs(k - k.T).max() <= 1e-14 * scale
    w = np.linalg.eigvalsh(k.toarray())
    assert w[0] > 0, w[:3]


@fast
@given(plates(), st.tuples(*[st.floats(-10, 10)] * 4))
def test_slopes_act_only_through_the_ring(plate, slopes):
    """A slope changes only the right-hand side, and only on nodes with a fixed neighbour on its side."""
    shape, h, coef, mask, rng = plate
    normal = np.array([0.0, 0.0, 1.0])
    plain = Stepper(shape + (3,), h, coef, dt=0.01, active=mask)
    sloped = Stepper(shape + (3,), h, coef, dt=0.01, slopes=slopes, normal=normal, active=mask)
    assert (plain.operator.K != sloped.operator.K).nnz == 0  # the operator is the same
    op = plain.operator
    for side in range(4):
        one = [0.0] * 4
        one[side] = slopes[side]
        q = static_solve(np.zeros(shape + (3,)), h, coef, one, normal, mask)
        rhs = op.K @ q.reshape(-1, 3)[op.index]  # = g, the slope load
        size = np.abs(rhs).max()
        ring = op.ghosts[:, side]
        assert np.abs(rhs[~ring]).max(initial=0.0) <= 1e-9 * max(size, 1e-300)
        assert np.abs(rhs[:, :2]).max() <= 1e-9 * max(size, 1e-300)  # along the normal only
        if slopes[side] != 0 and ring.any():
            assert size > 0


# ----------------------------------------------------------------------------------------------
# region selection: deterministic and independent of the vertex and face order


@st.composite
def patchy_sheets(draw):
    """A bumpy lattice sheet with random holes (which make pieces and pieces that touch at a vertex),
    sometimes a fin on an edge (non-manifold), and a few spheres."""
    m = draw(st.integers(3, 10))
    n = draw(st.integers(3, 10))
    rng = np.random.default_rng(draw(seeds))
    x, y = np.meshgrid(np.arange(m, dtype=float), np.arange(n, dtype=float), indexing="ij")
    z = 0.3 * rng.normal(size=x.shape)
    v = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(m * n).reshape(m, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    f = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    keep = rng.random(len(f)) >= draw(st.floats(0.0, 0.6))
    if not keep.any():
        keep[0] = True
    f = f[keep]
    if draw(st.booleans()):  # a fin: a third face on an edge
        e = f[rng.integers(len(f))]
        v = np.vstack([v, v[e[0]] + [0.0, 0.0, 1.5]])
        f = np.vstack([f, [e[0], e[1], len(v) - 1]])
    used = np.unique(f)
    remap = np.full(len(v), -1)
    remap[used] = np.arange(used.size)
    v, f = v[used], remap[f]
    spheres = []
    for _ in range(draw(st.integers(1, 3))):
        center = v[rng.integers(len(v))] + rng.normal(scale=0.5, size=3)
        spheres.append(Sphere(center, float(rng.uniform(0.5, 3.0))))
    return v, f, spheres, rng


def selection(v, f, spheres):
    prep = PreparedMesh.build(v, f)
    inside = vertices_in_spheres(prep, spheres)
    return inside, select_pieces(prep, inside)


def canonical(pieces, to_original=None):
    """Pieces as comparable sets: (vertices, moved vertices, faces as vertex sets, enclosed)."""
    out = []
    for p in pieces:
        ids = p.vertices if to_original is None else to_original[p.vertices]
        faces = frozenset(frozenset(ids[face].tolist()) for face in p.faces)
        out.append((frozenset(ids.tolist()), frozenset(ids[p.inside].tolist()), faces, p.enclosed))
    return sorted(out, key=lambda t: (sorted(t[0]), sorted(t[1])))


@fast
@given(patchy_sheets())
def test_region_selection_is_deterministic(sheet):
    v, f, spheres, _ = sheet
    first, second = selection(v, f, spheres), selection(v, f, spheres)
    assert np.array_equal(first[0], second[0])
    assert canonical(first[1]) == canonical(second[1])


@fast
@given(patchy_sheets())
def test_region_selection_does_not_depend_on_vertex_or_face_order(sheet):
    v, f, spheres, rng = sheet
    inside, pieces = selection(v, f, spheres)
    perm = rng.permutation(len(v))  # new vertex k is old vertex perm[k]
    new_of_old = np.argsort(perm)
    faces = new_of_old[f][rng.permutation(len(f))]
    faces = np.take_along_axis(faces, (np.arange(3) + rng.integers(3, size=(len(faces), 1))) % 3, axis=1)
    inside2, pieces2 = selection(v[perm], faces, spheres)
    assert np.array_equal(np.sort(perm[inside2]), inside)
    assert canonical(pieces2, perm) == canonical(pieces)
    # every vertex inside moves with exactly one piece (or stays, in a closed piece)
    moved = np.concatenate([p.vertices[p.inside] for p in pieces if not p.enclosed] or [np.zeros(0, int)])
    assert moved.size == np.unique(moved).size


def test_two_equal_pieces_touching_at_a_vertex_give_it_to_the_same_piece_whatever_the_order():
    """A bow tie: two triangles sharing only a vertex; the shared vertex moves with one of them, the
    same one (by position) whichever way the mesh is numbered."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    f = np.array([[0, 1, 2], [0, 3, 4]])
    spheres = [Sphere(np.array([0.0, 0.0, 0.0]), 0.5)]
    owners = set()
    for perm in ([0, 1, 2, 3, 4], [0, 3, 4, 1, 2], [4, 3, 0, 2, 1]):
        perm = np.array(perm)
        new_of_old = np.argsort(perm)
        for faces in (new_of_old[f], new_of_old[f][::-1]):
            _, pieces = selection(v[perm], faces, spheres)
            owner = [p for p in pieces if p.inside.any()]
            assert len(owner) == 1
            owners.add(frozenset(map(tuple, v[perm][owner[0].vertices].tolist())))
    assert len(owners) == 1, owners
