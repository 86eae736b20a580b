"""Issue 14, the surface plate: proxygrid's dent on spherical caps (and a cylinder) against converged references.

    python -m benchmarks.study_cap [--resolutions 33 65] [--angles 10 30 60 90 120]
                                   [--projections conformal boundary-first] [--subdivisions 6]
                                   [--order-resolutions 17 33 65] [--order-angle 30]
                                   [--no-libigl] [--no-cylinder] [--bunny]

The cap. A unit icosphere (``trimesh.creation.icosphere(subdivisions)``; 6: 41k vertices), a force at
its vertex at the pole (0, 0, 1) pushing inward (direction = minus the outward normal there, kind
"sphere", magnitude 1), ``Material(b=1, c=2, d=1)``. The deformation radius is the chord of the
geodesic half-angle alpha, r = 2 R sin(alpha / 2), so the region (the ball of radius r around the
pole vertex) is the spherical cap of half-angle alpha; the force radius is the chord of alpha / 2.
The reference (tests/_plate_reference.py) is the clamped surface plate D (Delta_LB)^2 w = q on the cap,
loaded within alpha / 2, w = w' = 0 on the rim, solved in closed form up to a quadrature accurate to
round-off.

How the two are compared. proxygrid's operator acts on each Cartesian component of the displacement
alike, and a "sphere" force has a fixed direction e, so the component d . e solves exactly the scalar
problem of the reference with load q (and the components across e vanish). So w_h = d . e (e = the
inward normal at the pole) is compared with w_ref(theta), theta the geodesic angle of the vertex from
the pole:

- peak = w_h(pole vertex) / w_ref(0);
- field = max over the cap's vertices (those inside the ball) of |w_h - w_ref(theta)| / w_ref(0).

This is the convention of issue 14's table: with it, today's main gives conformal 0.99 / 0.92 / 0.73 /
0.46 / 0.22 and boundary-first 0.98 / 0.80 / 0.41 / 0.12 / 0.015 at 10 / 30 / 60 / 90 / 120 degrees
(65 nodes). A "radial" force (the load along the local normal, magnitude -1) is not the reference's
problem (each component then carries q n_i) and gives 0.91 at 30 degrees.

Also printed: the observed order in the grid at ``--order-angle`` over ``--order-resolutions`` (of the
peak error and of the field error, against the reference); libigl's cotangent bilaplacian on the same
cap of the mesh (``K = L' M^-1 L``, the vertices inside the ball free, two rings of vertices around
them held at zero: the rim clamped); the cylinder of issue 14 (radius 1, force at (1, 0, 0) along -x,
deformation radius 1, force radius 0.5) against its Ritz reference (the cylinder is developable, so the
surface plate is a flat plate on the unrolled region); with ``--bunny``, the map independence on the
bunny (conformal against boundary-first at 10 seeded forces, the difference of the fields / the peak).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time

import numpy as np

import proxygrid as pg

from ._common import ROOT, print_table

PROJECTIONS = ("conformal", "boundary-first")
MATERIAL = dict(b=1.0, c=2.0, d=1.0)


def plate_reference():
    """tests/_plate_reference.py, loaded by path (the tests are not a package)."""
    name = "_plate_reference"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "tests" / "_plate_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


# ------------------------------------------------------------------ the spherical cap
class Sphere:
    """The unit icosphere, its pole vertex, the inward direction there and each vertex's geodesic angle."""

    def __init__(self, subdivisions: int = 6):
        import trimesh

        m = trimesh.creation.icosphere(subdivisions=subdivisions)
        self.vertices = np.asarray(m.vertices, float)
        self.faces = np.asarray(m.faces, np.int64)
        self.mesh = pg.load_mesh((self.vertices, self.faces), name=f"icosphere-{subdivisions}")
        self.radius = 1.0
        self.pole = int(np.argmax(self.vertices @ np.array([0.0, 0.0, 1.0])))
        self.center = self.vertices[self.pole]
        self.inward = -self.center / np.linalg.norm(self.center)
        unit = self.vertices / np.linalg.norm(self.vertices, axis=1)[:, None]
        self.theta = np.arccos(np.clip(unit @ -self.inward, -1.0, 1.0))

    def force(self, alpha_deg: float, load: float = 0.5) -> pg.Force:
        """The issue's force: region = the cap of half-angle alpha, load within ``load`` alpha
        (1: the whole cap)."""
        a = math.radians(alpha_deg)
        return pg.Force(center=self.center, direction=self.inward, magnitude=1.0,
                        force_radius=2 * self.radius * math.sin(load * a / 2),
                        deform_radius=2 * self.radius * math.sin(a / 2))

    def cap(self, alpha_deg: float) -> np.ndarray:
        """The vertices inside the deformation ball (the cap's vertices)."""
        r = 2 * self.radius * math.sin(math.radians(alpha_deg) / 2)
        return np.flatnonzero(np.linalg.norm(self.vertices - self.center, axis=1) < r)

    def reference(self, alpha_deg: float, load: float = 0.5):
        a = math.radians(alpha_deg)
        return plate_reference().cap_reference(a, load * a, q=1.0, D=MATERIAL["b"], R=self.radius)

    def errors(self, alpha_deg: float, displacement: np.ndarray, load: float = 0.5) -> dict:
        """peak ratio and field error of a displacement (n, 3) against the reference."""
        ref = self.reference(alpha_deg, load)
        cap = self.cap(alpha_deg)
        w = displacement @ self.inward
        field = float(np.abs(w[cap] - ref(self.theta[cap])).max() / ref.peak)
        return {"peak": float(w[self.pole] / ref.peak), "field": field, "cap_vertices": int(cap.size)}


def cap_row(sphere: Sphere, alpha: float, projection: str, resolution: int, load: float = 0.5) -> dict:
    """One proxygrid solve on the cap: peak ratio, field error, seconds."""
    t = time.perf_counter()
    report = pg.DeformReport()
    out = pg.deform(sphere.mesh, [sphere.force(alpha, load)], pg.Material(**MATERIAL), resolution=resolution,
                    projection=projection, report=report)
    seconds = time.perf_counter() - t
    row = {"alpha": alpha, "projection": projection, "resolution": resolution}
    row.update(sphere.errors(alpha, out - sphere.vertices, load))
    row.update(seconds=seconds, skipped=len(report.skipped))
    return row


def libigl_row(sphere: Sphere, alpha: float) -> dict:
    """libigl's cotangent bilaplacian on the same cap of the mesh."""
    ref_mod = plate_reference()
    f = sphere.force(alpha).at(1.0)
    t = time.perf_counter()
    d = ref_mod.igl_clamped_plate(sphere.vertices, sphere.faces, f.center, f.direction, f.magnitude,
                                  f.force_radius, f.deform_radius, D=MATERIAL["b"])
    row = {"alpha": alpha, "projection": "libigl", "resolution": None}
    row.update(sphere.errors(alpha, d))
    row.update(seconds=time.perf_counter() - t, skipped=0)
    return row


def observed_orders(errors, resolutions) -> list[float]:
    """Orders between successive grids, h = 1 / (resolution - 1)."""
    h = 1.0 / (np.asarray(resolutions, float) - 1)
    e = np.asarray(errors, float)
    return [float(np.log(e[i] / e[i + 1]) / np.log(h[i] / h[i + 1])) for i in range(len(e) - 1)]


def order_rows(sphere: Sphere, alpha: float, resolutions, projections, loads=(0.5, 1.0)) -> list[dict]:
    """Errors and observed orders over the resolutions, for the load within alpha / 2 (the issue's) and
    over the whole cap (whose edge is the clamped rim: no load edge inside the region)."""
    rows = []
    for load, p in ((load, p) for load in loads for p in projections):
        res = [cap_row(sphere, alpha, p, n, load) for n in resolutions]
        peak_err = [abs(r["peak"] - 1) for r in res]
        field_err = [r["field"] for r in res]
        rows.append({"alpha": alpha, "load": f"{load:g} alpha", "projection": p,
                     "resolutions": "/".join(map(str, resolutions)),
                     "peak_errors": " ".join(f"{e:.3g}" for e in peak_err),
                     "peak_orders": " ".join(f"{o:.2f}" for o in observed_orders(peak_err, resolutions)),
                     "field_errors": " ".join(f"{e:.3g}" for e in field_err),
                     "field_orders": " ".join(f"{o:.2f}" for o in observed_orders(field_err, resolutions))})
    return rows


# ------------------------------------------------------------------ the cylinder
def cylinder_rows(resolutions, projections, n_around: int = 384):
    """Issue 14's cylinder: proxygrid and libigl (on ``cylinder_mesh(n_around)``) against the Ritz reference.

    Returns (rows, the CylinderReference).
    """
    ref_mod = plate_reference()
    case = ref_mod.CYLINDER_CASE
    ref = ref_mod.cylinder_reference(case)
    V, F = ref_mod.cylinder_mesh(n_around, case.radius, case.length)
    mesh = pg.load_mesh((V, F), name=f"cylinder-{n_around}")
    c, e = np.asarray(case.center, float), np.asarray(case.direction, float)
    inside = np.flatnonzero(np.linalg.norm(V - c, axis=1) < case.deform_radius)
    centre = int(np.argmin(np.linalg.norm(V - c, axis=1)))
    w_ref = ref(V[inside])
    force = pg.Force(center=c, direction=e, magnitude=case.magnitude, force_radius=case.force_radius,
                     deform_radius=case.deform_radius)

    def row(method, resolution, d, seconds):
        w = d @ e
        return {"method": method, "resolution": resolution, "region_vertices": int(inside.size),
                "peak": float(w[centre] / ref.peak),
                "field": float(np.abs(w[inside] - w_ref).max() / ref.peak), "seconds": seconds}

    rows = []
    for p in projections:
        for n in resolutions:
            t = time.perf_counter()
            out = pg.deform(mesh, [force], pg.Material(**MATERIAL), resolution=n, projection=p)
            rows.append(row(p, n, out - V, time.perf_counter() - t))
    if have_igl():
        t = time.perf_counter()
        d = ref_mod.igl_clamped_plate(V, F, c, e, case.magnitude, case.force_radius, case.deform_radius, case.D)
        rows.append(row("libigl", None, d, time.perf_counter() - t))
    return rows, ref


def have_igl() -> bool:
    return importlib.util.find_spec("igl") is not None


# ------------------------------------------------------------------ the bunny: map independence
def bunny_rows(resolution: int = 65, ratio: float = 1.0) -> list[dict]:
    """Conformal against boundary-first on the bunny at the 10 seeded forces of
    benchmarks.resolution_independence (force radius ``ratio`` times the deformation radius, as there):
    the largest difference of the displacements / the larger peak."""
    from ._common import have_bunny
    from .resolution_independence import cases

    if not have_bunny():
        return []
    bunny, _, forces = cases()
    rows = []
    for k, (center, direction, R) in enumerate(forces):
        f = pg.Force(center=center, direction=direction, magnitude=1.0, force_radius=ratio * R, deform_radius=R)
        d = {p: pg.deform(bunny, [f], pg.Material(**MATERIAL), resolution=resolution, projection=p)
             - bunny.vertices for p in PROJECTIONS}
        a, b = d[PROJECTIONS[0]], d[PROJECTIONS[1]]
        peak = max(np.linalg.norm(a, axis=1).max(), np.linalg.norm(b, axis=1).max())
        rows.append({"force": k, "peak_ratio": float(np.linalg.norm(b, axis=1).max() / np.linalg.norm(a, axis=1).max()),
                     "difference": float(np.linalg.norm(a - b, axis=1).max() / peak)})
    return rows


# ------------------------------------------------------------------ main
def parse(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.study_cap", description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolutions", type=int, nargs="+", default=[33, 65])
    ap.add_argument("--angles", type=float, nargs="+", default=[10, 30, 60, 90, 120])
    ap.add_argument("--projections", nargs="+", default=list(PROJECTIONS))
    ap.add_argument("--subdivisions", type=int, default=6, help="icosphere subdivisions (6: 41k vertices)")
    ap.add_argument("--order-angle", type=float, default=30.0)
    ap.add_argument("--order-resolutions", type=int, nargs="+", default=[17, 33, 65])
    ap.add_argument("--no-libigl", action="store_true", help="skip libigl's line")
    ap.add_argument("--no-cylinder", action="store_true", help="skip the cylinder")
    ap.add_argument("--bunny", action="store_true", help="also the map independence on the bunny (65 nodes)")
    ap.add_argument("--bunny-ratio", type=float, default=1.0, help="the bunny's force radius / deformation radius")
    return ap.parse_args(argv)


def main(argv=None) -> dict:
    args = parse(argv)
    start = time.perf_counter()
    sphere = Sphere(args.subdivisions)
    refs = [{"alpha": a, "beta": a / 2, "w0": sphere.reference(a).peak,
             "flat_disc_w0": flat_patch_w0(a), "cap_vertices": int(sphere.cap(a).size)} for a in args.angles]
    print_table("reference: clamped surface plate on the cap, q = D = R = 1, load within alpha/2 "
                "(flat_disc_w0: the flat disc of radius R alpha, same load)", refs,
                formats={"w0": ".10g", "flat_disc_w0": ".6g"})
    rows = [cap_row(sphere, a, p, n) for a in args.angles for p in args.projections for n in args.resolutions]
    if not args.no_libigl and have_igl():
        rows += [libigl_row(sphere, a) for a in args.angles]
    print_table(f"cap on the icosphere ({args.subdivisions} subdivisions, {len(sphere.vertices)} vertices): "
                "peak = w_h(pole) / w_ref(0), field = max |w_h - w_ref| / w_ref(0) over the cap's vertices",
                rows, ["alpha", "projection", "resolution", "cap_vertices", "peak", "field", "seconds"],
                formats={"peak": ".4f", "field": ".4f", "seconds": ".2f"})
    table = {(r["alpha"], r["projection"], r["resolution"]): r["peak"] for r in rows}
    n_max = max(args.resolutions)
    summary = [{"projection": p, **{f"{a:g} deg": table.get((a, p, n_max)) for a in args.angles}}
               for p in args.projections]
    if not args.no_libigl and have_igl():
        summary.append({"projection": "libigl", **{f"{a:g} deg": table.get((a, "libigl", None)) for a in args.angles}})
    print_table(f"peak / reference peak at resolution {n_max} (issue 14's table)", summary,
                formats={f"{a:g} deg": ".3f" for a in args.angles})
    orders = order_rows(sphere, args.order_angle, args.order_resolutions, args.projections)
    print_table(f"observed order in the grid at {args.order_angle:g} deg (errors against the reference)", orders)
    result = {"references": refs, "rows": rows, "orders": orders}
    if not args.no_cylinder:
        cyl, ref = cylinder_rows(args.resolutions, args.projections)
        print_table(f"cylinder (radius 1, force at (1,0,0) along -x, deformation radius 1, force radius 0.5): "
                    f"against the Ritz reference w0 = {ref.peak:.8f} +- {ref.uncertainty:.1e}", cyl,
                    formats={"peak": ".4f", "field": ".4f", "seconds": ".2f"})
        result["cylinder"] = cyl
    if args.bunny:
        bun = bunny_rows(65, args.bunny_ratio)
        print_table(f"bunny, 10 seeded forces, force radius {args.bunny_ratio:g} R, resolution 65: boundary-first "
                    "against conformal (difference = max |d_c - d_bf| / peak)", bun,
                    formats={"peak_ratio": ".4f", "difference": ".4f"})
        result["bunny"] = bun
    print(f"\n{time.perf_counter() - start:.0f} s")
    return result


def flat_patch_w0(alpha_deg: float) -> float:
    """The flat clamped disc of radius a = alpha (R = 1) loaded within a / 2 (Timoshenko)."""
    a = math.radians(alpha_deg)
    r0 = a / 2
    return r0**2 * (4 * a * a - 3 * r0**2 + 4 * r0**2 * math.log(r0 / a)) / 64


if __name__ == "__main__":
    main()
