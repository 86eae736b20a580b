"""One static deform of the twice-subdivided bunny (about 556k vertices), a region of 5 % of the surface.

    python -m benchmarks.deform_bunny      (from the project root; reads ../shared/meshes)
"""
import time

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.prepared import prepared
b = pg.load_mesh("../shared/meshes/stanford-bunny.obj")
v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(b.welded_vertices, b.welded_faces))
t = time.perf_counter(); m = pg.load_mesh((v, f)); prep = prepared(m); tp = time.perf_counter() - t
print("vertices", len(m.vertices), f"preparation (weld, kd-tree, incidence) {tp*1e3:.0f} ms")
V = m.welded_vertices
area = trimesh.Trimesh(v, f, process=False).area
c = V[np.argmax(V[:, 1])]  # near the top of the head
# radius so the region is about 5% of the surface
R = np.sqrt(0.05 * area / np.pi)
force = pg.Force(c, [0, -1, 0], 1.0, R / 3, R)
for proj in ("planar", "conformal"):
    pg.deform(m, [force], resolution=65, projection=proj)
    ts = []
    for _ in range(5):
        t = time.perf_counter(); rep = pg.DeformReport(); pg.deform(m, [force], resolution=65, projection=proj, report=rep); ts.append(time.perf_counter() - t)
    print(proj, f"deform {min(ts)*1e3:.0f} ms (best of 5), region vertices {len(rep.grids[0].moved)} methods {[g.method for g in rep.grids]}")
