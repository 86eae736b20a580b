"""The bunny against its one-step midpoint subdivision (the same surface): peaks and fields per force.

    python -m benchmarks.resolution_independence [resolution] [force_radius_ratio] [projection]

For 10 seeded force positions, prints the peak ratio (coarse / fine) and the largest difference of the
displacement fields at the original vertices, relative to the fine peak.
"""

import sys
from pathlib import Path

import numpy as np
import trimesh

from proxygrid import Force, deform, load_mesh

MESHES = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def cases(n: int = 10, seed: int = 11):
    """The bunny, its subdivision, and the seeded (center, direction, radius) of each force."""
    bunny = load_mesh(MESHES / "stanford-bunny.obj")
    v2, f2 = trimesh.remesh.subdivide(bunny.welded_vertices, bunny.welded_faces)
    fine = load_mesh((v2, f2))
    rng = np.random.default_rng(seed)
    V = bunny.welded_vertices
    diag = np.linalg.norm(V.max(0) - V.min(0))
    out = []
    for p in rng.choice(len(V), size=n, replace=False):
        R = 0.1 * diag * rng.uniform(0.7, 1.3)
        out.append((V[p], rng.normal(size=3), R))
    return bunny, fine, out


def compare(resolution: int, ratio: float = 1.0, projection: str = "conformal"):
    """[(peak ratio, field difference / fine peak)] for the 10 positions."""
    bunny, fine, forces = cases()
    n = len(bunny.welded_vertices)
    rows = []
    for center, direction, R in forces:
        force = Force(center, direction, 1.0, ratio * R, R)
        a = deform(bunny, [force], resolution=resolution, projection=projection) - bunny.vertices
        b = deform(fine, [force], resolution=resolution, projection=projection)[:n] - fine.vertices[:n]
        pa, pb = np.linalg.norm(a, axis=1).max(), np.linalg.norm(b, axis=1).max()
        rows.append((pa / pb, np.linalg.norm(a - b, axis=1).max() / pb))
    return rows


def main() -> None:
    res = int(sys.argv[1]) if len(sys.argv) > 1 else 129
    ratio = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    proj = sys.argv[3] if len(sys.argv) > 3 else "conformal"
    rows = compare(res, ratio, proj)
    print(f"resolution {res}, force_radius {ratio:g} R, {proj}")
    print(" k   peak ratio   field diff / peak")
    for k, (r, d) in enumerate(rows):
        print(f"{k:2d}   {r:10.4f}   {d:10.4f}")
    r = np.array(rows)
    print(f"max |peak ratio - 1| {np.abs(r[:, 0] - 1).max():.4f}, max field diff {r[:, 1].max():.4f}")


if __name__ == "__main__":
    main()
