"""One static deform of the twice-subdivided bunny (about 556k vertices), a region of 5 % of the surface.

    python -m benchmarks.deform_bunny      (from the project root; reads ../shared/meshes)
"""

import time

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.prepared import prepared


def main() -> None:
    b = pg.load_mesh("../shared/meshes/stanford-bunny.obj")
    v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(b.welded_vertices, b.welded_faces))
    t = time.perf_counter()
    m = pg.load_mesh((v, f))
    prepared(m)
    tp = time.perf_counter() - t
    print("vertices", len(m.vertices), f"preparation (weld, kd-tree, incidence) {tp * 1e3:.0f} ms")
    V = m.welded_vertices
    area = trimesh.Trimesh(v, f, process=False).area
    center = V[np.argmax(V[:, 1])]  # the top of the head
    radius = np.sqrt(0.05 * area / np.pi)  # a region of about 5 % of the surface
    force = pg.Force(center, [0, -1, 0], 1.0, radius / 3, radius)
    for proj in ("planar", "conformal"):
        pg.deform(m, [force], resolution=65, projection=proj)
        times = []
        for _ in range(5):
            rep = pg.DeformReport()
            t = time.perf_counter()
            pg.deform(m, [force], resolution=65, projection=proj, report=rep)
            times.append(time.perf_counter() - t)
        methods = [g.method for g in rep.grids]
        print(f"{proj}: deform {min(times) * 1e3:.0f} ms (best of 5), "
              f"{len(rep.grids[0].moved)} region vertices, maps used {methods}")


if __name__ == "__main__":
    main()
