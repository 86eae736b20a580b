"""The piece cut at the region's edge (proxygrid.pipeline.cut) and what it gives the plate.

- the cut points lie on the sphere, the part inside lies in the ball, and its area is that of
  the polygon through the cut points (no gaps, no overlaps), in the faces' own winding;
- a mesh and its midpoint subdivision share every cut point of the mesh (the same surface cut in
  the same place), so the part inside has the same border whatever the density;
- a hole in the mesh inside the sphere clamps the plate where the surface ends: a flat annulus
  (hole of radius a, sphere of radius R) against the clamped annular plate's analytic deflection,
  converging at second order as the grid refines (a staircase at the hole would be first order).
"""

import numpy as np
import pytest
import trimesh

from benchmarks._common import random_sheet
from proxygrid import Force, Material, ProxygridWarning, deform
from proxygrid.pipeline.cut import split_patch
from proxygrid.pipeline.shapes import Shape, inside_any


def _sheet_piece(V, F, c, R):
    inside = inside_any(V, [Shape(c, c, R)])
    faces = F[inside[F].any(axis=1)]
    return inside, faces


def test_cut_points_on_the_sphere_and_the_part_inside_tiles_the_polygon():
    V, F = random_sheet(2500, 1.5, seed=4)
    c, R = np.array([0.1, -0.05, 0.0]), 0.8
    inside, faces = _sheet_piece(V, F, c, R)
    split = split_patch(V, faces, inside, [Shape(c, c, R)])
    cuts = split.points[len(V) :]
    np.testing.assert_allclose(np.linalg.norm(cuts - c, axis=1), R, rtol=1e-12)
    tri = split.points[split.inside_faces]
    assert (np.linalg.norm(tri - c, axis=2) <= R * (1 + 1e-12)).all()
    # signed areas in the plane: all of the faces' winding, summing to the cut polygon's area
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    signed = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    base = np.sign(np.cross(V[F[0, 1]] - V[F[0, 0]], V[F[0, 2]] - V[F[0, 0]])[2])
    assert (signed * base > 0).all()
    ang = np.arctan2(cuts[:, 1] - c[1], cuts[:, 0] - c[0])
    ring = cuts[np.argsort(ang)]
    polygon = 0.5 * abs(np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) * ring[:, 1]))
    np.testing.assert_allclose(abs(signed.sum()), polygon, rtol=1e-9)
    assert abs(polygon / (np.pi * R * R) - 1) < 2e-3


def test_a_mesh_and_its_subdivision_are_cut_in_the_same_places():
    V, F = random_sheet(400, 1.0, seed=9)
    V = V.copy()
    V[:, 2] = 0.3 * np.sin(2 * V[:, 0]) * np.cos(V[:, 1])  # a curved sheet
    V2, F2 = trimesh.remesh.subdivide(V, F)
    c, R = np.array([0.05, 0.1, 0.2]), 0.6
    coarse = split_patch(V, *_sheet_piece(V, F, c, R)[::-1], [Shape(c, c, R)])
    inside2, faces2 = _sheet_piece(V2, F2, c, R)
    fine = split_patch(V2, faces2, inside2, [Shape(c, c, R)])
    a, b = coarse.points[len(V) :], fine.points[len(V2) :]
    assert len(b) > len(a)
    # every cut point of the mesh is one of its subdivision's
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2).min(axis=1)
    assert d.max() < 1e-12


def _annulus_sheet(a, outer, rings, sectors):
    r = np.linspace(a, outer, rings)
    t = np.linspace(0, 2 * np.pi, sectors, endpoint=False)
    Rr, T = np.meshgrid(r, t, indexing="ij")
    V = np.c_[(Rr * np.cos(T)).ravel(), (Rr * np.sin(T)).ravel(), np.zeros(Rr.size)]
    idx = np.arange(Rr.size).reshape(rings, sectors)
    nxt = np.roll(idx, -1, axis=1)
    p, q, s, u = idx[:-1], nxt[:-1], nxt[1:], idx[1:]
    F = np.r_[np.c_[p.ravel(), q.ravel(), s.ravel()], np.c_[p.ravel(), s.ravel(), u.ravel()]]
    return V, F


def _clamped_annulus(a, R, r):
    """Deflection of an annular plate clamped at r = a and r = R under a unit uniform load (D = 1):
    w = r^4/64 + A + B r^2 + C ln r + E r^2 ln r with w = w' = 0 at both edges."""
    def rows(x):
        return (
            [1.0, x * x, np.log(x), x * x * np.log(x)],
            [0.0, 2 * x, 1 / x, 2 * x * np.log(x) + x],
        )

    ra, rb = rows(a), rows(R)
    M = np.array([ra[0], ra[1], rb[0], rb[1]])
    rhs = -np.array([a**4 / 64, a**3 / 16, R**4 / 64, R**3 / 16])
    A, B, C, E = np.linalg.solve(M, rhs)
    return r**4 / 64 + A + B * r * r + C * np.log(r) + E * r * r * np.log(r)


@pytest.mark.parametrize("projection", ["conformal", "planar"])
def test_a_hole_inside_the_sphere_clamps_where_the_surface_ends(projection):
    a, R = 0.3, 1.0
    V, F = _annulus_sheet(a, 1.4, 60, 240)
    r = np.linspace(a, R, 2001)
    exact = _clamped_annulus(a, R, r)
    peak = exact.max()
    errors = []
    for res in (33, 65, 129):
        force = Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 1.5 * R, R)  # the load over the whole annulus
        with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: its force radius 1.5 exceeds its deformation"):
            out = deform((V, F), [force], Material(b=1.0, c=2.0, d=1.0), resolution=res, projection=projection)
        w = -(out - V)[:, 2]
        rv = np.linalg.norm(V[:, :2], axis=1)
        inside = rv < R
        want = _clamped_annulus(a, R, rv[inside])
        errors.append(float(np.abs(w[inside] - want).max() / peak))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\nclamped annulus a/R = {a}, {projection}: errors {errors}, orders {orders}")
    assert errors[-1] < 1e-2  # 15 %, 3.0 %, 0.78 % at 33, 65, 129
    assert orders.min() > 1.6


def _bowtie() -> tuple[np.ndarray, np.ndarray]:
    """Two fans, around (0, 0) and (2, 0), joined by two triangles across the edge (1, -1)-(1, 1)."""
    ring = np.array([[np.cos(t), np.sin(t)] for t in np.linspace(0, 2 * np.pi, 9)[:-1]]) * 0.4
    flat = np.concatenate([[[0.0, 0.0]], ring, [[2.0, 0.0]], ring + [2.0, 0.0], [[1.0, -1.0], [1.0, 1.0]]])
    fan = [[0, 1 + k, 1 + (k + 1) % 8] for k in range(8)] + [[9, 10 + k, 10 + (k + 1) % 8] for k in range(8)]
    join = [[1, 18, 19], [10 + 4, 19, 18]]  # ring points (0.4, 0) and (1.6, 0)
    return np.column_stack([flat, np.zeros(len(flat))]), np.array(fan + join)


def test_the_part_inside_counts_its_pieces_as_the_cut_faces_do():
    # the count from the piece's own adjacency (`cut._inside_pieces`) equals the count of the cut
    # faces' pieces, on two lobes joined only outside the sphere and on spheres over a bunny
    from benchmarks._common import bunny
    from proxygrid.pipeline.cut import _inside_pieces
    from proxygrid.pipeline.select import PreparedMesh, select_pieces, vertices_in_shapes
    from proxygrid.topology import face_adjacency, n_pieces

    cases = []
    verts, faces = _bowtie()
    cases.append((PreparedMesh.build(verts, faces), [np.zeros(3), np.array([2.0, 0.0, 0.0])], 0.5))
    b = bunny(0)
    rng = np.random.default_rng(5)
    prep = PreparedMesh.build(b.welded_vertices, b.welded_faces)
    ext = float(np.ptp(b.welded_vertices, axis=0).max())
    for _ in range(12):
        centers = list(b.welded_vertices[rng.integers(0, len(b.welded_vertices), size=rng.integers(1, 3))])
        cases.append((prep, centers, float(rng.uniform(0.05, 0.3)) * ext))
    counts = []
    for prep, centers, r in cases:
        shapes = [Shape(c, c, r) for c in centers]
        for piece in select_pieces(prep, vertices_in_shapes(prep, shapes)):
            inside = inside_any(prep.vertices[piece.vertices], shapes)
            if inside[piece.faces].all() or not inside[piece.faces].any(axis=1).all():
                continue
            split = split_patch(prep.vertices[piece.vertices], piece.faces, inside, shapes)
            ref = n_pieces(face_adjacency(split.inside_faces), len(split.inside_faces))
            assert _inside_pieces(piece, inside) == ref
            assert _inside_pieces(piece._replace(adjacency=None), inside) == ref
            counts.append(ref)
    assert counts[0] == 2 and len(counts) > 10  # the bowtie's two lobes
