"""One static deform of the twice-subdivided bunny (about 556k vertices), a region of 5 % of the surface.

    python -m benchmarks.deform_bunny [--resolution 65] [--repeat 5]   (from the project root)

Prints the one-time preparation of the mesh (welding, KD-tree, incidence), then per projection the
best of ``--repeat`` deforms, in all and by stage (region, projection, grid and lifting, solve,
transfer), for two regions: the top of the head (the base of the ears: curved) and the back (a
gentle dome).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.pipeline.select import prepared

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"
STAGES = ("region", "projection", "grid", "solve", "transfer")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=65)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    b = pg.load_mesh(MESHES / "stanford-bunny.obj")
    v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(b.welded_vertices, b.welded_faces))
    t = time.perf_counter()
    m = pg.load_mesh((v, f))
    prepared(m)
    tp = time.perf_counter() - t
    print(f"{len(m.vertices)} vertices; preparation once per mesh (weld, kd-tree, incidence): {tp * 1e3:.0f} ms")
    V = m.welded_vertices
    area = trimesh.Trimesh(v, f, process=False).area
    radius = np.sqrt(0.05 * area / np.pi)  # a region of about 5 % of the surface
    places = {"head top": (V[np.argmax(V[:, 1])], [0, -1, 0]), "back": (V[np.argmin(V[:, 2])], [0, 0, 1])}
    for label, (center, direction) in places.items():
        force = pg.Force(center, direction, 1.0, radius / 3, radius)
        for proj in ("planar", "conformal", "boundary-first"):
            pg.deform(m, [force], resolution=args.resolution, projection=proj)
            best, best_rep = np.inf, None
            for _ in range(args.repeat):
                rep = pg.DeformReport()
                t = time.perf_counter()
                pg.deform(m, [force], resolution=args.resolution, projection=proj, report=rep)
                wall = time.perf_counter() - t
                if wall < best:
                    best, best_rep = wall, rep
            stages = ", ".join(f"{k} {best_rep.timings.get(k, 0.0) * 1e3:.1f}" for k in STAGES)
            methods = [g.method for g in best_rep.grids]
            moved = sum(len(g.moved) for g in best_rep.grids)
            print(f"{label:8s} {proj:14s}: {best * 1e3:6.1f} ms (best of {args.repeat}; ms by stage: {stages}); "
                  f"{moved} region vertices, maps used {methods}")


if __name__ == "__main__":
    main()
