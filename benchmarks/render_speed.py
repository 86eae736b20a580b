"""The render's first frame and later frames on the bunny, against the simulation's time per frame
(issues 5 and 18).

    python -m benchmarks.render_speed [--frames 10] [--size 1280x720] [--repeat 3] [--warm-up] [--big]

For the bunny (../shared/meshes/stanford-bunny.obj, about 35k vertices; ``--big`` adds its
twice-subdivided version, about 556k): a force that presses on the head (ramping up over 6 frames,
then held; fps 24, dt 1/240: 10 substeps a frame), its deformation radius covering about 5 % of
the surface. The frames are computed first (the simulation's time per frame), then rendered
off-screen with every frame drawn anew (no copies of unchanged frames), the default look.

Reported, in one fresh process:

- ``import``: loading pyvista, vtk and matplotlib (once per process; the command line does it while
  it checks the render options, before the simulation);
- ``first image (cold)``: from the `render_frames` call to the first image written, in the
  process's first sequence (the render window, its OpenGL context and the shaders are made; with
  ``--warm-up``, `proxygrid.render.frames.warm_up` made them before the simulation, as the command line does);
- ``first image (warm)``: the same in a later sequence, which draws in the plotter the first one
  kept; best of ``--repeat``;
- ``later frames``: the median time between two images; and the ratios of the first images to it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.render.options import RenderOptions, parse_size
from proxygrid.pipeline.select import prepared

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT / ".." / "shared" / "meshes" / "stanford-bunny.obj"


def scene_for(mesh: pg.Mesh, resolution: int) -> pg.Scene:
    V, F = mesh.welded_vertices, mesh.welded_faces
    area = trimesh.Trimesh(V, F, process=False).area
    radius = float(np.sqrt(0.05 * area / np.pi))
    top = V[np.argmax(V[:, 1])]
    force = pg.Force(top, [0, -1, 0], {1: 0.0, 6: 40.0}, radius / 3, radius)
    return pg.Scene(mesh, pg.Material(density=1.0, damping=20.0), [force], fps=24, dt=1 / 240,
                    resolution=resolution)


def render_once(held, scene, size) -> tuple[float, float, int]:
    """(seconds to the first image, median seconds between later images, images rendered)."""
    from proxygrid.render.frames import render_frames

    stamps: list[float] = []
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        result = render_frames(held, out, scene=scene, options=RenderOptions(size=size), copy_unchanged=False,
                               on_frame=lambda fr, status: stamps.append(time.perf_counter()))
    return stamps[0] - t, statistics.median(np.diff(stamps)), result.rendered


def measure(label: str, mesh: pg.Mesh, frames: int, size: tuple[int, int], resolution: int, repeat: int) -> dict:
    prepared(mesh)
    scene = scene_for(mesh, resolution)
    scene.frame(scene.start_frame)
    t = time.perf_counter()
    held = [scene.frame(scene.start_frame)] + list(scene.frames(scene.start_frame + 1, scene.start_frame + frames - 1))
    simulate = (time.perf_counter() - t) / (frames - 1)
    cold, later, rendered = render_once(held, scene, size)
    warm = [render_once(held, scene, size) for _ in range(repeat)]
    best_warm = min(w[0] for w in warm)
    later = min([later] + [w[1] for w in warm])
    row = {"mesh": label, "vertices": len(mesh.welded_vertices), "frames": frames, "cold_s": cold,
           "warm_s": best_warm, "later_s": later, "simulate_s": simulate}
    print(f"{label}: {row['vertices']:,} vertices, {frames} frames at {size[0]}x{size[1]} ({rendered} rendered): "
          f"first image {cold:.2f} s cold ({cold / later:.1f} x a later frame), {best_warm * 1e3:.0f} ms warm "
          f"({best_warm / later:.1f} x); later frames {later * 1e3:.0f} ms; simulation {simulate * 1e3:.0f} ms/frame")
    return row


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--size", type=parse_size, default=(1280, 720))
    parser.add_argument("--resolution", type=int, default=33)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--big", action="store_true", help="also the twice-subdivided bunny")
    parser.add_argument("--warm-up", action="store_true", help="set the renderer up first, as the command line does")
    args = parser.parse_args(argv)
    bunny = pg.load_mesh(BUNNY)
    loaded = "pyvista" in sys.modules
    t = time.perf_counter()
    import pyvista  # noqa: F401
    import pyvista.plotting  # noqa: F401
    from matplotlib import colormaps  # noqa: F401

    print(f"import of pyvista, vtk and matplotlib: {time.perf_counter() - t:.2f} s" + (" (already loaded)" if loaded
                                                                                      else ""))
    if args.warm_up:
        from proxygrid.render.frames import warm_up

        t = time.perf_counter()
        warm_up()
        print(f"warm_up (render window, OpenGL context, shaders): {time.perf_counter() - t:.2f} s")
    measure("bunny", bunny, args.frames, args.size, args.resolution, args.repeat)
    if args.big:
        v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(bunny.welded_vertices, bunny.welded_faces))
        measure("bunny x2", pg.load_mesh((v, f), name="bunny-sub2"), args.frames, args.size, args.resolution,
                args.repeat)


if __name__ == "__main__":
    main()
