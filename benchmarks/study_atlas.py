"""The atlas of overlapping charts against one map, on a tube clamped at both ends (issue 29).

    python -m benchmarks.study_atlas [--quick]

The tube of `benchmarks.atlas_meshes.tube` (radius a = 0.25, length 4, 40 vertices round, 4,122
vertices), one force on its side at (a, 0, 0) along -x, force radius R / 3, R = 2 a and 4 a (the
whole circumference inside the sphere), conformal map, 33 / 65 / 129 nodes: the peak and field error
against the grid-free reference (`benchmarks.truth`, levels 0 to 2), with the atlas and with it
refused (one map: the mean-value embedding the fallback gives), the charts used and the seconds of
the deform. ``--quick``: R = 2 a at 33 and 65 nodes. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Sequence

import numpy as np

import proxygrid as pg
from proxygrid.pipeline import run
from proxygrid.stats import DeformReport

from . import truth as T
from ._common import along, welded_displacement
from .atlas_meshes import tube

RADIUS = 0.25


def one_run(mesh, ref, R: float, resolution: int, atlas: bool) -> dict:
    """One deform against the reference: peak and field error, seconds, charts (0: one map)."""
    c, d = np.array([RADIUS, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])
    real = run.build_atlas
    if not atlas:
        run.build_atlas = lambda *a, **k: "refused by the study"
    try:
        report = DeformReport()
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pg.ProxygridWarning)
            out = pg.deform(mesh, [pg.Force(c, d, 1.0, R / 3, R)], resolution=resolution, report=report)
        seconds = time.perf_counter() - t0
    finally:
        run.build_atlas = real
    w = along(welded_displacement(mesh, out), d)
    e = w[ref.vertices] - ref.extrapolated
    charts = int(report.atlases[0].split(": ")[-1].split(" charts")[0]) if report.atlases else 0
    return dict(peak=float(w[ref.vertices].max() / ref.peak - 1), field=float(np.abs(e).max() / ref.peak),
                seconds=seconds, charts=charts)


def study(quick: bool = False) -> list[dict]:
    v, f = tube(RADIUS, 4.0, 40)
    mesh = pg.Mesh(v, f)
    rows = []
    for k in (2,) if quick else (2, 4):
        R = k * RADIUS
        ref = T.truth((v, f), [RADIUS, 0, 0], [-1, 0, 0], 1.0, R / 3, R, levels=(0, 1, 2))
        for res in (33, 65) if quick else (33, 65, 129):
            rows.append(dict(R=f"{k} a", nodes=res, reference=ref.peak, uncertainty=ref.relative_uncertainty,
                             atlas=one_run(mesh, ref, R, res, True), one=one_run(mesh, ref, R, res, False)))
    return rows


def table(rows: Sequence[dict]) -> str:
    out = ["| R | nodes | atlas peak / field | charts | s | one map peak / field | s |",
           "|---|---:|---|---:|---:|---|---:|"]
    for r in rows:
        a, o = r["atlas"], r["one"]
        out.append(f"| {r['R']} | {r['nodes']} | {100 * a['peak']:+.2f} / {100 * a['field']:.2f} % | {a['charts']} | "
                   f"{a['seconds']:.2f} | {100 * o['peak']:+.2f} / {100 * o['field']:.2f} % | {o['seconds']:.2f} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.study_atlas", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="R = 2 a at 33 and 65 nodes only")
    args = parser.parse_args(argv)
    print(table(study(args.quick)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
