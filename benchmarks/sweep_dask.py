"""A sweep of CPU-bound cases on Dask: serial in this process, --workers 1 and --workers 2.

    python -m benchmarks.sweep_dask [--cases 8] [--frames 24] [--resolution 33] [--repeat 2] [--out DIR]

Each case is the demo's finger pressing into data/sheet.obj (9,800 triangles) with another stiffness
b; the figures are the best of ``--repeat`` walls of the whole sweep (cluster start-up included, and
separately), the sum of the cases' own seconds, and the per-case overhead of the cluster:
(wall on one worker - start-up - the serial sweep's wall) / cases.
"""

from __future__ import annotations

import argparse
import tempfile
import textwrap
import time
from pathlib import Path

from proxygrid.farm.cluster import client_for
from proxygrid.farm.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
SCENE = """
    mesh = "{mesh}"
    frames = [1, {frames}]
    [material]
    density = 1.0
    damping = 6.0
    [[force]]
    center = [0.0, 0.0, 0.0]
    direction = [0.0, 0.0, -1.0]
    magnitude = {{1 = 0.0, 8 = 400.0}}
    force_radius = 0.15
    deform_radius = 0.45
    [grid]
    resolution = {resolution}
"""


def _one(scene: Path, params: dict, workers: int, out: Path) -> dict:
    started = time.perf_counter()
    with client_for(workers, None) as client:
        ready = time.perf_counter()
        rows = sweep(scene, params, client=client, workers=workers, out=out, overwrite=True)
    wall = time.perf_counter() - started
    assert all(r["status"] == "ok" for r in rows), rows
    return {"workers": workers, "wall": wall, "startup": ready - started, "sweep": wall - (ready - started),
            "case_seconds": sum(r["seconds"] for r in rows)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=8)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--resolution", type=int, default=33)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="sweep-bench-")) if args.out is None else args.out
    folder.mkdir(parents=True, exist_ok=True)
    scene = folder / "scene.toml"
    scene.write_text(textwrap.dedent(SCENE.format(mesh=ROOT / "data" / "sheet.obj", frames=args.frames,
                                                  resolution=args.resolution)))
    params = {"material.b": f"0.5:2:{args.cases}"}
    best: dict[int, dict] = {}
    for _ in range(args.repeat):
        for workers in (0, 1, 2):
            run = _one(scene, params, workers, folder / f"w{workers}")
            if workers not in best or run["wall"] < best[workers]["wall"]:
                best[workers] = run
    serial = best[0]["wall"]
    print(f"{args.cases} cases, {args.frames} frames, resolution {args.resolution}; best of {args.repeat}")
    print(f"{'workers':>8} {'wall s':>8} {'start-up s':>10} {'sweep s':>8} {'cases s':>8} {'speed-up':>8}")
    for workers, r in best.items():
        print(f"{workers:>8} {r['wall']:8.2f} {r['startup']:10.2f} {r['sweep']:8.2f} {r['case_seconds']:8.2f} "
              f"{serial / r['wall']:8.2f}")
    overhead = (best[1]["sweep"] - serial) / args.cases
    print(f"per-case overhead of the cluster (one worker, start-up excluded): {overhead * 1000:.0f} ms")
    print(f"speed-up of 2 workers on the sweep alone (start-up excluded): {serial / best[2]['sweep']:.2f}")


if __name__ == "__main__":
    main()
