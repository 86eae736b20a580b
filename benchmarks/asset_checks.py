"""The real-asset checks of issue 15, at seeded positions on the shared meshes (and on any mesh).

    python -m benchmarks.asset_checks [--count 20] [--resolution 33] [--seed 15]

A poke as a new user would make it: a force at a random vertex, pushing along minus its normal,
deformation radius 6 to 7.5 % of the bounding box's diagonal, force radius a third of it, the load
scaled so the peak displacement is a fifth of the radius (the static solution is linear in the
load). Per position: the crack ratio (largest strain across the region's edge over the largest
strain inside; a crack where >= 1), the triangles flipped, the layer figure (for vertices of
different pieces within 1 % of R of each other at rest, inside the region: their largest difference
of displacement over the peak; under 0.1 asked), the motion of the vertex nearest the center over
the peak (at least 0.5 asked), what moved outside the region (nothing asked) and the deform's time.

Uses only the public API, so the same script measures any version of the package.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from proxygrid import DeformReport, Force, deform, load_mesh

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"
NAMES = ("stanford-bunny", "spot", "suzanne", "teapot")


class Poke(NamedTuple):
    center: np.ndarray
    direction: np.ndarray
    radius: float


class Checks(NamedTuple):
    crack: float
    flips: int
    layer: float
    nearest: float
    outside: float
    seconds: float
    warnings: int


def normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    p = vertices[faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    vn = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-300)


def pokes(vertices: np.ndarray, faces: np.ndarray, seed: int, count: int) -> list[Poke]:
    """Seeded pokes at vertices of the mesh (see the module docstring)."""
    rng = np.random.default_rng(seed)
    diag = float(np.linalg.norm(vertices.max(0) - vertices.min(0)))
    vn = normals(vertices, faces)
    usable = np.flatnonzero(np.linalg.norm(vn, axis=1) > 0.5)  # vertices with a normal
    at = usable[rng.choice(usable.size, size=min(count, usable.size), replace=False)]
    return [Poke(vertices[i].copy(), -vn[i], diag * rng.uniform(0.06, 0.075)) for i in at]


def piece_labels(faces: np.ndarray, n: int) -> np.ndarray:
    """The connected piece of each vertex (through shared vertices)."""
    rows = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    cols = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    graph = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def force_of(poke: Poke, magnitude: float) -> Force:
    return Force(poke.center, poke.direction, magnitude, poke.radius / 3, poke.radius)


def displacement(vertices, faces, poke: Poke, resolution: int, **options) -> tuple[np.ndarray, float, list[str]]:
    """The poke's displacement with the peak scaled to a fifth of the radius; seconds; the warnings
    of the scaled deform."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        d = deform((vertices, faces), [force_of(poke, 1.0)], resolution=resolution, **options) - vertices
        top = float(np.linalg.norm(d, axis=1).max())
        if top == 0:
            return d, 0.0, [str(w.message) for w in caught]
        caught.clear()
        scale = 0.2 * poke.radius / top
        t0 = time.perf_counter()
        d = deform((vertices, faces), [force_of(poke, scale)], resolution=resolution,
                   report=DeformReport(), **options) - vertices
        seconds = time.perf_counter() - t0
    return d, seconds, [str(w.message) for w in caught]


def checks(vertices: np.ndarray, faces: np.ndarray, poke: Poke, d: np.ndarray, seconds=0.0, notes=()) -> Checks:
    """The figures of the module docstring for one poke's displacement ``d`` of every vertex."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    mag = np.linalg.norm(d, axis=1)
    top = float(mag.max())
    moved = mag > 0
    length = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    strain = np.linalg.norm(d[e[:, 0]] - d[e[:, 1]], axis=1) / np.maximum(length, 1e-300)
    crossing = moved[e[:, 0]] != moved[e[:, 1]]
    inner = moved[e[:, 0]] & moved[e[:, 1]]
    crack = float(strain[crossing].max() / strain[inner].max()) if crossing.any() and inner.any() else 0.0
    p0, p1 = vertices[faces], (vertices + d)[faces]
    n0 = np.cross(p0[:, 1] - p0[:, 0], p0[:, 2] - p0[:, 0])
    n1 = np.cross(p1[:, 1] - p1[:, 0], p1[:, 2] - p1[:, 0])
    flips = int(np.sum((np.einsum("ij,ij->i", n0, n1) < 0) & moved[faces].any(axis=1)))
    dist = np.linalg.norm(vertices - poke.center, axis=1)
    inside = dist < poke.radius
    labels = piece_labels(faces, len(vertices))
    layer = 0.0
    ids = np.flatnonzero(inside)
    if ids.size > 1 and top > 0:
        pairs = cKDTree(vertices[ids]).query_pairs(0.01 * poke.radius, output_type="ndarray")
        a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
        other = labels[a] != labels[b]
        if other.any():
            layer = float(np.linalg.norm(d[a[other]] - d[b[other]], axis=1).max() / top)
    nearest = float(mag[int(np.argmin(dist))] / top) if top > 0 else 0.0
    outside = float(mag[~inside].max()) if (~inside).any() else 0.0
    return Checks(crack, flips, layer, nearest, outside, seconds, len(notes))


def run_mesh(vertices, faces, seed: int, count: int, resolution: int) -> list[Checks]:
    out = []
    for poke in pokes(vertices, faces, seed, count):
        d, seconds, notes = displacement(vertices, faces, poke, resolution)
        out.append(checks(vertices, faces, poke, d, seconds, notes))
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--resolution", type=int, default=33)
    parser.add_argument("--seed", type=int, default=15)
    args = parser.parse_args(argv)
    print("mesh            crack max  (>=1)  flips  layer max  nearest min  outside  ms median  warnings")
    for name in NAMES:
        mesh = load_mesh(MESHES / f"{name}.obj")
        rows = run_mesh(mesh.welded_vertices, mesh.welded_faces, args.seed, args.count, args.resolution)
        c = np.array([r.crack for r in rows])
        print(f"{name:15s} {c.max():9.3f} {int((c >= 1).sum()):6d} {sum(r.flips for r in rows):6d} "
              f"{max(r.layer for r in rows):10.3f} {min(r.nearest for r in rows):12.3f} "
              f"{max(r.outside for r in rows):8.2g} {1e3 * np.median([r.seconds for r in rows]):10.1f} "
              f"{sum(r.warnings for r in rows):9d}")


if __name__ == "__main__":
    main()
