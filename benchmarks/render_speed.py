"""Milliseconds per rendered frame at 1280 x 720, against the simulation's own time per frame (issue 5).

    python -m benchmarks.render_speed [--frames 24] [--size 1280x720]   (from the project root)

For the bunny (../shared/meshes/stanford-bunny.obj, about 35k vertices) and its twice-subdivided
version (trimesh.remesh.subdivide twice, about 556k vertices): a force that presses on the head
(ramping up over 6 frames, then held; fps 24, dt 1/240: 10 substeps per frame), deformation radius
covering about 5 % of the surface. The frames are computed first (the simulation's time per frame),
then rendered off-screen with every frame drawn anew (no copies of unchanged frames) and the default
overlays; the per-frame render time is the median over the frames after the first, the set-up (plotter,
first pass for the camera and color range, first frame) is given apart.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.select import prepared
from proxygrid.render_options import parse_size

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT / ".." / "shared" / "meshes" / "stanford-bunny.obj"


def scene_for(mesh: pg.Mesh, frames: int, resolution: int) -> pg.Scene:
    V, F = mesh.welded_vertices, mesh.welded_faces
    area = trimesh.Trimesh(V, F, process=False).area
    radius = float(np.sqrt(0.05 * area / np.pi))
    top = V[np.argmax(V[:, 1])]
    force = pg.Force(top, [0, -1, 0], {1: 0.0, 6: 40.0}, radius / 3, radius)
    return pg.Scene(mesh, pg.Material(density=1.0, damping=20.0), [force], fps=24, dt=1 / 240,
                    resolution=resolution)


def measure(label: str, mesh: pg.Mesh, frames: int, size: tuple[int, int], resolution: int) -> None:
    from proxygrid.render import render_frames

    prepared(mesh)
    scene = scene_for(mesh, frames, resolution)
    scene.frame(scene.start_frame)
    t = time.perf_counter()
    held = [scene.frame(scene.start_frame)] + list(scene.frames(scene.start_frame + 1, scene.start_frame + frames - 1))
    simulate = (time.perf_counter() - t) / (frames - 1)
    summary = scene.summary()
    solved = frames - 1 - sum(summary["skipped"].values())
    per_solved = simulate * (frames - 1) / max(solved, 1)
    stamps: list[float] = []
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        result = render_frames(held, out, scene=scene, size=size, copy_unchanged=False,
                               on_frame=lambda fr, status: stamps.append(time.perf_counter()))
        total = time.perf_counter() - t
    per_frame = statistics.median(np.diff(stamps))
    setup = stamps[0] - t
    print(f"{label}: {len(mesh.welded_vertices):,} vertices, {frames} frames at {size[0]}x{size[1]}: "
          f"render {per_frame * 1e3:.0f} ms/frame (set-up and first frame {setup:.2f} s, total {total:.1f} s, "
          f"{result.rendered} rendered); simulation {simulate * 1e3:.0f} ms/frame "
          f"({summary['solves']} solves; {per_solved * 1e3:.0f} ms per frame that solved, "
          f"{solved} of {frames - 1}); "
          f"render / simulation {per_frame / simulate:.2f}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--size", type=parse_size, default=(1280, 720))
    parser.add_argument("--resolution", type=int, default=33)
    args = parser.parse_args(argv)
    bunny = pg.load_mesh(BUNNY)
    measure("bunny", bunny, args.frames, args.size, args.resolution)
    v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(bunny.welded_vertices, bunny.welded_faces))
    measure("bunny x2", pg.load_mesh((v, f), name="bunny-sub2"), args.frames, args.size, args.resolution)


if __name__ == "__main__":
    main()
