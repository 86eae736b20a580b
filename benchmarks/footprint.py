"""Peak resident memory and time of preparing a mesh and of its first and a later static deform.

    python -m benchmarks.footprint [--levels 0 1 2 3] [--resolution 65] [--source file arrays]
                                                                        (from the project root)

The bunny midpoint-subdivided 0 to 3 times (35k, 139k, 556k and 2.2M vertices; ``_common.bunny``'s
subdivision) is made once and saved as .npy and binary PLY in a temporary folder; each level is then
measured in a fresh subprocess, which reports, for each phase, the wall time and the peak resident set
size above the interpreter with proxygrid imported (VmHWM, reset between phases through
/proc/self/clear_refs). Two ways to come by the mesh (``--source``):

- ``file``: ``load_mesh`` reads the PLY, as the CLI does; the Mesh's arrays are the only copy;
- ``arrays``: the caller loads the .npy arrays, hands them to ``load_mesh`` and keeps them; the Mesh
  copies them (so it never goes stale), so the process holds them twice.

The force is ``_common.bunny_force_site``'s (the top of the head, a region of 5 % of the surface),
conformal, ``--resolution`` nodes per side. "arrays" is the size of the mesh's own vertex and face
arrays (float64 and int64; they are part of every peak, and so is the caller's copy with ``arrays``),
the unit of issue 21's budget: a deform's peak should stay within 4 times that plus what the grid needs
("grid MB": `proxygrid.budget.grid_need` of each grid the deform built, to build it and to solve on it;
"peak / budget" at most 1).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ._common import ROOT, print_table

PHASES = ("prepare", "first deform", "later deform")
SOURCES = ("file", "arrays")


def _status(key: str) -> int:
    """A /proc/self/status field in bytes (VmHWM, VmRSS)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def _reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")


def _child(folder: Path, level: int, resolution: int, source: str) -> dict:
    """One level, measured in this (fresh) process: seconds and peak RSS (MB, above the interpreter
    with proxygrid imported, before anything is read) of each phase."""
    import proxygrid as pg
    from proxygrid import budget
    from proxygrid.pipeline.select import prepared

    site = json.loads((folder / "site.json").read_text())  # the base bunny's: the same site at every level
    interpreter = _status("VmRSS")
    force = pg.Force(site["center"], site["direction"], 1.0, site["radius"] / 3, site["radius"])
    out: dict = {"source": source, "level": level}
    held = None  # the caller's own arrays (source "arrays"), kept through every phase
    mesh = None
    for phase in PHASES:
        _reset_peak()
        t = time.perf_counter()
        if phase == "prepare":
            if source == "arrays":
                held = (np.load(folder / f"v{level}.npy"), np.load(folder / f"f{level}.npy"))
                mesh = pg.load_mesh(held)
            else:
                mesh = pg.load_mesh(folder / f"bunny{level}.ply")
            prepared(mesh)
            out["vertices"] = len(mesh.vertices)
            out["arrays MB"] = (mesh.vertices.nbytes + mesh.faces.nbytes) / 1e6
        else:
            report = pg.DeformReport()
            pg.deform(mesh, [force], resolution=resolution, report=report)
        out[f"{phase} s"] = time.perf_counter() - t
        out[f"{phase} peak MB"] = (_status("VmHWM") - interpreter) / 1e6
    out["peak / arrays"] = max(out[f"{p} peak MB"] for p in PHASES[1:]) / out["arrays MB"]
    # issue 21's budget: 4 times the arrays plus what the grids need (to build, and to solve on them)
    out["grid MB"] = sum(sum(budget.grid_need(g.shape, "sphere")) for g in report.grids) / 1e6
    out["peak / budget"] = (max(out[f"{p} peak MB"] for p in PHASES[1:])
                            / (4 * out["arrays MB"] + out["grid MB"]))
    return out


def _make_meshes(folder: Path, levels: list[int]) -> None:
    import trimesh

    import proxygrid as pg

    from ._common import BUNNY, bunny_force_site

    center, direction, radius = bunny_force_site()
    (folder / "site.json").write_text(json.dumps(
        {"center": np.asarray(center).tolist(), "direction": np.asarray(direction).tolist(), "radius": radius}))
    base = pg.load_mesh(BUNNY)
    v, f = base.welded_vertices, base.welded_faces
    for level in range(max(levels) + 1):
        if level in levels:
            np.save(folder / f"v{level}.npy", np.ascontiguousarray(v, dtype=np.float64))
            np.save(folder / f"f{level}.npy", np.ascontiguousarray(f, dtype=np.int64))
            pg.save_mesh(folder / f"bunny{level}.ply", (v, f))
        if level < max(levels):
            v, f = trimesh.remesh.subdivide(v, f)


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--resolution", type=int, default=65)
    parser.add_argument("--source", nargs="+", choices=SOURCES, default=list(SOURCES),
                        help="read the PLY (as the CLI does), or hand in arrays the caller keeps (default both)")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--keep", type=Path, metavar="DIR", help="make (or reuse) the meshes in DIR and keep them")
    args = parser.parse_args(argv)
    if args.child is not None:
        print(json.dumps(_child(args.child, args.levels[0], args.resolution, args.source[0])))
        return []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) if args.keep is None else args.keep
        folder.mkdir(parents=True, exist_ok=True)
        made = [folder / f"{stem}{level}.{ext}" for level in args.levels
                for stem, ext in (("v", "npy"), ("f", "npy"), ("bunny", "ply"))]
        if not all(path.exists() for path in made) or not (folder / "site.json").exists():
            _make_meshes(folder, args.levels)
        for source in args.source:
            for level in args.levels:
                run = subprocess.run(
                    [sys.executable, "-m", "benchmarks.footprint", "--child", str(folder), "--levels", str(level),
                     "--resolution", str(args.resolution), "--source", source],
                    cwd=ROOT, capture_output=True, text=True, check=True,
                )
                rows.append(json.loads(run.stdout.strip().splitlines()[-1]))
                print_table("footprint", rows[-1:])
    print_table("footprint (all levels)", rows)
    return rows


if __name__ == "__main__":
    main()
