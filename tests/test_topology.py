"""proxygrid.topology: the compact renumbering helpers and the face adjacency's two sorting paths."""

import numpy as np
import pytest

from proxygrid import topology
from proxygrid.topology import compact, distinct, face_adjacency


@pytest.mark.parametrize("size", [0, 1, 7, 5000])
def test_distinct_and_compact_are_np_unique(size):
    rng = np.random.default_rng(size)
    n = 3 * size + 5
    values = rng.integers(0, n, size=(size, 3))
    ref, inverse = np.unique(values, return_inverse=True)
    np.testing.assert_array_equal(distinct(values, n), ref)
    out, local = compact(values, n)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(local, inverse.reshape(values.shape))
    assert out.dtype == np.int64 and local.dtype == np.int64 and local.shape == values.shape


def reference_neighbours(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) face across each edge (-1 unless exactly two faces share it) and whether it runs the
    edge the same way, by a dictionary of edges (test only)."""
    seen: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for f, tri in enumerate(faces.tolist()):
        for j in range(3):
            a, b = tri[j], tri[(j + 1) % 3]
            seen.setdefault((min(a, b), max(a, b)), []).append((f, j))
    nbr = np.full(faces.shape, -1)
    same = np.zeros(faces.shape, dtype=bool)
    for users in seen.values():
        if len(users) == 2:
            (f, j), (g, k) = users
            fwd_f = faces[f, j] < faces[f, (j + 1) % 3]
            fwd_g = faces[g, k] < faces[g, (k + 1) % 3]
            nbr[f, j], nbr[g, k] = g, f
            same[f, j] = same[g, k] = fwd_f == fwd_g
    return nbr, same


@pytest.mark.parametrize("wide_keys", [False, True])
def test_face_adjacency_with_flips_and_a_non_manifold_edge(monkeypatch, wide_keys):
    # a lattice with some faces flipped, and a fin of two faces on one of its edges (three and
    # four faces on that edge: not manifold)
    idx = np.arange(36).reshape(6, 6)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                            np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
    faces[::7] = faces[::7][:, [0, 2, 1]]
    faces = np.concatenate([faces, [[0, 7, 36], [7, 0, 37]]])
    faces = np.random.default_rng(3).permutation(faces)
    if wide_keys:  # keys too wide for the one-sort path: the argsort
        monkeypatch.setattr(topology, "_sorted_keys", _argsort_only)
    adj = face_adjacency(faces)
    nbr, same = reference_neighbours(faces)
    np.testing.assert_array_equal(adj.nbr, nbr)
    np.testing.assert_array_equal(adj.same[nbr >= 0], same[nbr >= 0])
    assert adj.n_nonmanifold == 1
    assert topology.n_pieces(adj, len(faces)) == 1


_sorted_keys = topology._sorted_keys


def _argsort_only(key, bound):
    return _sorted_keys(key, np.iinfo(np.int64).max)


def test_sums_over_the_faces_touching_marked_vertices_are_the_same_bits():
    from proxygrid.topology import faces_touching, vertex_normals

    rng = np.random.default_rng(4)
    points = rng.random((200, 3))
    faces = rng.integers(0, 200, size=(600, 3))
    marked = rng.random(200) < 0.2
    near = faces_touching(faces, marked)
    assert 0 < near.sum() < len(faces)
    full = vertex_normals(points, faces, unit=False)
    part = vertex_normals(points, faces[near], unit=False)
    np.testing.assert_array_equal(part[marked], full[marked])


def test_face_centroids_are_the_mean_of_the_corners_to_the_bit():
    from proxygrid.topology import face_centroids

    rng = np.random.default_rng(7)
    points = rng.normal(size=(500, 3)) * 1e3
    faces = rng.integers(0, 500, size=(2000, 3))
    np.testing.assert_array_equal(face_centroids(points, faces), points[faces].mean(axis=1))


def test_signed_areas_by_coordinate_are_the_same_bits():
    from proxygrid.pipeline.flatten.geometry import signed_areas

    rng = np.random.default_rng(8)
    uv = rng.normal(size=(300, 2))
    faces = rng.integers(0, 300, size=(1000, 3))
    q0, q1, q2 = uv[faces[:, 0]], uv[faces[:, 1]], uv[faces[:, 2]]
    d1, d2 = q1 - q0, q2 - q0
    np.testing.assert_array_equal(signed_areas(uv, faces), 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]))


def test_orient_fast_path_and_the_border_read_off_the_adjacency():
    """A consistently wound patch is returned as it is, with its adjacency; the patch's border read
    off that adjacency is `border_edges`' exactly, holes included; a patch with a face wound the
    other way is re-wound and carries no adjacency."""
    from proxygrid.pipeline.flatten.geometry import patch_geometry
    from proxygrid.topology import border_edges, orient

    n = 9
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    f = np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])
    hole = np.isin(f, [4 * n + 4]).any(axis=1)  # the six faces round the middle vertex: a hole
    f = f[~hole]
    o = orient(f)
    assert o.consistent and o.n_pieces == 1 and o.adjacency is not None
    np.testing.assert_array_equal(o.faces, f)
    with_adj = patch_geometry(v, o.faces, o.adjacency)
    without = patch_geometry(v, o.faces)
    np.testing.assert_array_equal(with_adj.border, without.border)
    np.testing.assert_array_equal(without.border, border_edges(without.faces, len(without.points)))
    assert len(with_adj.border) == 4 * (n - 1) + 6
    bad = f.copy()
    bad[7] = bad[7][[0, 2, 1]]
    o2 = orient(bad)
    assert o2.consistent and o2.adjacency is None
    np.testing.assert_array_equal(o2.faces, f)
