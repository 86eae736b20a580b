"""Frames per second of a Scene, without file output (issue 4's measure).

    python -m benchmarks.scene_fps [--frames 48] [--scheme S --dt DT] [--projections conformal]

The twice-subdivided bunny (about 556k vertices), a region of about 5 % of the surface, resolution 65,
the Scene's default scheme and substep (generalized-alpha, 6 substeps a frame at 24 fps; ``--scheme euler
--dt 0.0041666666666666667`` is the default before issue 20): a force held in place and one moving every frame,
for both projections; then the demo scene if data/demo.toml exists. Prints frames per second and the
seconds per frame by stage.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.pipeline.select import prepared

ROOT = Path(__file__).resolve().parents[1]


def run(scene: pg.Scene, frames: int) -> tuple[float, dict]:
    scene.frame(scene.start_frame)
    t = time.perf_counter()
    for _ in scene.frames(scene.start_frame + 1, scene.start_frame + frames):
        pass
    wall = time.perf_counter() - t
    return frames / wall, scene.summary()


def report(label: str, fps: float, summary: dict, frames: int) -> None:
    stages = ", ".join(f"{k} {v / frames * 1e3:.1f}" for k, v in summary["time"].items())
    print(f"{label}: {fps:.1f} frames/s ({1e3 / fps:.1f} ms/frame; by stage, ms/frame: {stages}); "
          f"solves {summary['solves']}, factorizations {summary['factorizations']}, skipped {summary['skipped']}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=48)
    parser.add_argument("--scheme", default=None, help="time scheme (default: the Scene's)")
    parser.add_argument("--dt", type=float, default=None, help="longest substep (default: the Scene's)")
    parser.add_argument("--projections", default="planar,conformal")
    args = parser.parse_args(argv)
    timing = {k: v for k, v in (("scheme", args.scheme), ("dt", args.dt)) if v is not None}
    b = pg.load_mesh(ROOT / ".." / "shared" / "meshes" / "stanford-bunny.obj")
    v, f = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(b.welded_vertices, b.welded_faces))
    mesh = pg.load_mesh((v, f), name="bunny-sub2")
    prepared(mesh)
    V = mesh.welded_vertices
    area = trimesh.Trimesh(v, f, process=False).area
    radius = float(np.sqrt(0.05 * area / np.pi))
    top = V[np.argmax(V[:, 1])]
    print(f"{len(V)} vertices, deformation radius {radius:.4f}, {args.frames} frames")
    material = pg.Material(density=1.0, damping=20.0)
    held = pg.Force(top, [0, -1, 0], 40.0, radius / 3, radius)
    # moving: one deformation radius across the head over the run, along x
    end = top + np.array([radius, 0.0, 0.0])
    end = V[np.argmin(np.linalg.norm(V - end, axis=1))]
    moving = pg.Force({1: top.tolist(), 1 + args.frames: end.tolist()}, [0, -1, 0], 40.0, radius / 3, radius)
    for proj in args.projections.split(","):
        for label, force in (("held", held), ("moving", moving)):
            scene = pg.Scene(mesh, material, [force], resolution=65, projection=proj, **timing)
            fps, summary = run(scene, args.frames)
            report(f"bunny x2 {proj:9s} {label:6s}", fps, summary, args.frames)
    demo = ROOT / "data" / "demo.toml"
    if demo.exists():
        from proxygrid.scene.scenefile import load_scene

        from proxygrid.scene.scenefile import build_scene

        sf = load_scene(demo)
        options = {**sf.spec.options, **timing}
        if options.get("scheme") != "generalized-alpha":
            options.pop("rho_inf", None)  # the demo's rho_inf is generalized-alpha's
        scene = build_scene(dataclasses.replace(sf.spec, options=options)) if timing else sf.scene
        first, last = sf.frames
        t = time.perf_counter()
        for _ in scene.frames(first, last):
            pass
        wall = time.perf_counter() - t
        n = last - first + 1
        report("demo scene", n / wall, scene.summary(), n)


if __name__ == "__main__":
    main()
