"""The open checks of the proxy-grid issue on the real meshes, position by position.

    python -m benchmarks.mesh_checks [--resolution 65] [--scale 0.06]

Prints, per mesh and seeded force position: the crack ratio (largest strain across the region's
edge over the largest strain inside it; a crack where >= 1), and for the bunny against its one-step
midpoint subdivision the peak ratio and the field difference (targets: peaks within 2 %, fields
within 3 % of the peak).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from proxygrid import Force, deform, load_mesh
from proxygrid.deform import DeformReport

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"


def forces_on(mesh, seed: int, count: int, scale: float):
    rng = np.random.default_rng(seed)
    V = mesh.welded_vertices
    diag = np.linalg.norm(V.max(0) - V.min(0))
    for p in rng.choice(len(V), size=count, replace=False):
        radius = scale * diag * rng.uniform(0.7, 1.3)
        yield Force(V[p] + rng.normal(scale=0.01 * diag, size=3), rng.normal(size=3), 1.0, radius / 3, radius)


def crack_ratios(mesh, resolution: int, scale: float, seed: int = 7, count: int = 20) -> list[float]:
    W = mesh.welded_vertices
    e = np.sort(np.concatenate([mesh.welded_faces[:, [0, 1]], mesh.welded_faces[:, [1, 2]],
                                mesh.welded_faces[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    out = []
    for force in forces_on(mesh, seed, count, scale):
        report = DeformReport()
        dw = np.zeros_like(W)
        dw[mesh.weld_index] = deform(mesh, [force], resolution=resolution, report=report) - mesh.vertices
        moved = np.linalg.norm(dw, axis=1) > 0
        held = np.zeros(len(W), bool)
        for ids in report.unmoved:
            held[ids] = True
        strain = np.linalg.norm(dw[e[:, 0]] - dw[e[:, 1]], axis=1) / np.linalg.norm(W[e[:, 0]] - W[e[:, 1]], axis=1)
        crossing = (moved[e[:, 0]] != moved[e[:, 1]]) & ~held[e].any(axis=1)
        inner = moved[e[:, 0]] & moved[e[:, 1]]
        out.append(float(strain[crossing].max() / strain[inner].max()) if crossing.any() and inner.any() else 0.0)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=65)
    parser.add_argument("--scale", type=float, default=0.06, help="deformation radius / mesh diagonal")
    args = parser.parse_args(argv)
    for name in ("stanford-bunny", "spot", "suzanne", "teapot"):
        r = crack_ratios(load_mesh(MESHES / f"{name}.obj"), args.resolution, args.scale)
        bad = [i for i, x in enumerate(r) if x >= 1]
        print(f"{name:15s} crack ratio max {max(r):.3f}, positions with a crack: {bad}")
    import trimesh

    bunny = load_mesh(MESHES / "stanford-bunny.obj")
    v2, f2 = trimesh.remesh.subdivide(bunny.welded_vertices, bunny.welded_faces)
    fine = load_mesh((v2, f2))
    n = len(bunny.welded_vertices)
    for k, force in enumerate(forces_on(bunny, 11, 10, 0.1)):
        a = deform(bunny, [force], resolution=33) - bunny.vertices
        b = deform(fine, [force], resolution=33)[:n] - v2[:n]
        pa, pb = np.linalg.norm(a, axis=1).max(), np.linalg.norm(b, axis=1).max()
        print(f"bunny vs subdivided, position {k}: peak ratio {pa / pb:.4f}, "
              f"field difference {np.linalg.norm(a - b, axis=1).max() / pb:.4f} of the peak")


if __name__ == "__main__":
    main()
