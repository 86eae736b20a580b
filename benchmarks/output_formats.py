"""Bytes and write time of a run's frames as OBJ, PLY, USD and PC2 (issue 17's measure).

    python -m benchmarks.output_formats [--repeat 2]      (from the project root; reads ../shared/meshes)

Two runs, each computed once and held in memory, then written in every format with
`proxygrid.io.frame_writers.write_frames` (best of --repeat, seconds of writing only): the demo scene
(data/demo.toml, 60 frames) and 60 frames of the once-subdivided bunny (trimesh.remesh.subdivide,
about 139k vertices) under a held force. Prints the bytes on disk, the write time, and for USD the
number of time samples.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.io.frame_writers import write_frames

ROOT = Path(__file__).resolve().parents[1]
FORMATS = ("obj", "ply", "usd", "pc2")


def demo_run() -> tuple[pg.Mesh, float, list]:
    from proxygrid.scene.scenefile import load_scene

    sf = load_scene(ROOT / "data" / "demo.toml")
    return sf.scene.mesh, sf.scene.fps, [(f.number, f.vertices) for f in sf.scene.frames(*sf.frames)]


def bunny_run(folder: Path, frames: int = 60) -> tuple[pg.Mesh, float, list]:
    b = pg.load_mesh(ROOT / ".." / "shared" / "meshes" / "stanford-bunny.obj")
    v, f = trimesh.remesh.subdivide(b.welded_vertices, b.welded_faces)
    mesh = pg.load_mesh(pg.save_mesh(folder / "bunny-sub1.obj", pg.load_mesh((v, f), name="bunny-sub1")))
    V = mesh.welded_vertices
    area = trimesh.Trimesh(v, f, process=False).area
    radius = float(np.sqrt(0.05 * area / np.pi))
    top = V[np.argmax(V[:, 1])]
    force = pg.Force(top, [0, -1, 0], 40.0, radius / 3, radius)
    scene = pg.Scene(mesh, pg.Material(density=1.0, damping=20.0), [force], resolution=33)
    return mesh, scene.fps, [(fr.number, fr.vertices) for fr in scene.frames(1, frames)]


def measure(label: str, mesh: pg.Mesh, fps: float, frames: list, repeat: int, folder: Path) -> None:
    distinct = 1 + sum(not np.array_equal(a[1], b[1]) for a, b in zip(frames, frames[1:], strict=False))
    print(f"{label}: {len(mesh.layout.positions) if mesh.layout else len(mesh.vertices)} positions, "
          f"{len(frames)} frames ({distinct} differ from the frame before)")
    for fmt in FORMATS:
        best = float("inf")
        for _ in range(repeat):
            out = folder / f"{label}-{fmt}"
            shutil.rmtree(out, ignore_errors=True)
            t = time.perf_counter()
            files = write_frames(out, mesh, frames, format=fmt, fps=fps)
            best = min(best, time.perf_counter() - t)
        size = sum(p.stat().st_size for p in files)
        extra = ""
        if fmt == "usd":
            from pxr import Usd, UsdGeom

            stage = Usd.Stage.Open(str(files[0]))
            points = UsdGeom.Mesh(stage.GetDefaultPrim().GetChildren()[0]).GetPointsAttr()
            extra = f", {len(points.GetTimeSamples())} samples"
        print(f"  {fmt}: {size / 1e6:8.2f} MB in {len(files)} files, write {best:6.2f} s{extra}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        measure("demo", *demo_run(), args.repeat, folder)
        measure("bunny-sub1", *bunny_run(folder), args.repeat, folder)


if __name__ == "__main__":
    main()
