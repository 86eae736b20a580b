"""proxygrid against the grid-free reference at seeded sites on the four shared meshes (issue 28).

    python -m benchmarks.study_truth [--quick] [--meshes NAME ...] [--sites NAME ...]
        [--resolutions N ...] [--projections NAME ...] [--json FILE] [--markdown FILE] [--plot [FILE]]

Per site: the reference of `benchmarks.truth` (the quadratic mixed plate, levels 0 to 2, and 3 where
that costs at most 180,000 unknowns: the coarse meshes, whose level 2 left up to 66 % of uncertainty
on suzanne), its peak, rate, asymptotic flag, uncertainty, unknowns and seconds; the topology of its
region (the piece under the force cut at the sphere, `truth.piece_under` and `truth.cut_at_sphere`):
border loops on the sphere (holding a cut point), inside it (none) and with an open border of the mesh,
Euler characteristic, tube (more than one loop on the sphere), R over the piece's median edge. Then
one timed `proxygrid.deform` per projection (`proxygrid.registry.projection_names`) and resolution
(33, 65, 129): peak error (proxygrid's peak over the reference's, minus 1) and field error (the largest
difference on the vertices that move, over the reference's peak), and of the grid of the piece under
the force (its `DeformReport`): the map used (``ProxyGrid.method``: another than the one asked for is
a fallback), the grids built, its active nodes over a disc's count pi (R/h)^2 (1 on a flat disc and,
by Archimedes, on a sphere), the scale sqrt(det g) over the active nodes as max/min and as its 95th
over its 5th percentile (1 for a flat map), the warnings.

Every site is pushed along minus its outward vertex normal (`truth.outward_normals`), magnitude 1,
deformation radius R = sqrt(0.05 area / pi) of its mesh and force radius R / 3 (`truth.bunny_sites`).
H is a mesh's extent along y (the up axis of all four); "nearest" means the nearest vertex.

- bunny: "head top" and "back" as `truth.bunny_sites` (the largest y, vertex 22820, the tip of the
  taller ear; the flattest of 300 seeded vertices, 18718). Down from the head top in steps of H / 100,
  the taller ear is the part of {y > t} (connected through edges) holding the head top at the last
  step before it holds the highest vertex outside it, the other ear's tip ("second ear"). "ear":
  nearest the centroid of the taller ear's vertices within 5 % of its height of its mid-height; "ear
  base": nearest that of its lowest 15 %. "base hole": nearest the centroid of the longest border
  loop (the holes are in the base) off the border; "base": likewise for all border vertices.
- spot (snout toward -z): "horn" the largest y, "ear" the largest x, "snout" the smallest z, "tail"
  the largest z, "hoof" the smallest y, "leg" the largest x in the part of {y < y_min + H / 8} holding
  the hoof, "back" the flattest as the bunny's.
- suzanne (facing +z): "ear" the largest x (its tip); "ear base" the vertex of that ear (the part of
  {x > x_c + 0.6 (x_max - x_c)} holding the tip, x_c mid-width) nearest the mesh's centroid; "nose"
  the largest z within 1 % of the width of mid-width, below the centroid; "eye rim" the head's vertex
  (its largest piece through manifold edges) nearest the centroid of the head's longest border loop
  (an eye socket); "head top" the largest y; "chin" the smallest y; "back" the smallest z.
- teapot (spout toward +x): "handle" the smallest x; "handle joint" nearest the centroid of the
  highest border loop centred at x < 0 (the handle's upper end, at the body); "spout tip" the largest
  x on the loop centred farthest along +x (the spout's open end); "spout" nearest the midpoint of the
  two loops centred farthest along +x (its end and its base); "rim" the largest z on the longest loop;
  "lid knob" the largest y; "body" the largest z; "bottom" the smallest y.
- each mesh: "random 1", "random 2", the first corners of two faces drawn with probability by area by
  ``numpy.random.default_rng(28)``.

A site needing more than 1.5 M unknowns at its last level (about 4^(L+1) per cut vertex) would be
listed, not solved (none does). ``--quick`` (the tests): the bunny's back at half its radius and spot's
back, levels 0 to 2, 33 and 65 nodes, the conformal map only (8 s).

The must-show (issue 28), per site and map: at 65 nodes the peak within 2 % and the field within 3 %
of the peak ("peak65", "field65"), at 129 both no larger than at 65 beyond the reference's own
uncertainty ("129>65"), at 33 the peak within 8 % ("peak33"). "ok": all met with the map asked for;
"fallback": another map was used (the targets apply only without; what fails is still listed);
"fails": the rest. The evidence is printed, not interpreted: fallback, tube, open borders inside, a
scale max/min above 4, active/disc outside 0.8 to 1.25, a reference not asymptotic or uncertain by
more than 0.5 %, fewer than 4 median edges across R, warnings (all of them in the JSON).

Output: the tables on stdout; ``--markdown FILE`` the same; ``--json FILE`` every number; ``--plot
[FILE]`` |peak error| against resolution, a panel per mesh, a line per site (conformal solid, planar
dashed, boundary-first dash-dotted; default docs/bench/study_truth.png). Files are written atomically.
The full run (37 sites, 333 deforms) took 3.9 min on two cores with one BLAS thread (9.6 to 19 min
with other work on them). Without fallback 19 of 65 (site, map) pairs met the must-show; with the
conformal map 8 of 27: the bunny's back, spot's snout and hoof, the teapot's handle joint, rim and
bottom, and one random site on each of the bunny and the teapot.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.sparse import coo_matrix, csgraph

from . import truth as tr
from ._common import along, errors_against, welded_displacement

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / ".." / "shared" / "meshes"
MESH_FILES = {"bunny": "stanford-bunny.obj", "spot": "spot.obj", "suzanne": "suzanne.obj", "teapot": "teapot.obj"}
DEFAULT_PLOT = ROOT / "docs" / "bench" / "study_truth.png"
#: Nodes per side, the reference's levels, the region's share of the surface, the random sites' seed.
RESOLUTIONS, LEVELS, AREA_FRACTION, SEED = (33, 65, 129), (0, 1, 2), 0.05, 28
#: The must-show targets: |peak error| at 65 and 33 nodes, field error at 65 (fractions of the peak).
PEAK_65, FIELD_65, PEAK_33 = 0.02, 0.03, 0.08
#: Evidence flags: the map's scale ratio, active nodes over a disc's count, the reference's uncertainty,
#: the deformation radius over the piece's median edge length.
SCALE_LIMIT, ACTIVE_BAND, REFERENCE_LIMIT, COARSE_LIMIT = 4.0, (0.8, 1.25), 0.005, 4.0
#: A site needing more unknowns at its last level is not solved; one level more where it costs at most
#: DEEP_UNKNOWNS (about 4^(L+1) per cut vertex).
MAX_UNKNOWNS, DEEP_UNKNOWNS = 1_500_000, 180_000
#: --quick: (mesh, site, radius scale), one site per mesh.
QUICK = (("bunny", "back", 0.5), ("spot", "back", 1.0))
STYLES = {"conformal": "-", "planar": "--", "boundary-first": "-."}


@dataclass
class Site:
    """One force: where, along what, how wide, the rule that chose it and the reference's levels."""
    mesh: str
    name: str
    vertex: int
    rule: str
    center: np.ndarray
    direction: np.ndarray
    force_radius: float
    deform_radius: float
    levels: tuple[int, ...] = LEVELS


# ------------------------------------------------------------------ geometry for the rules
def _component(faces: np.ndarray, keep: np.ndarray, vertex: int) -> np.ndarray:
    """(n,) bool: the vertices of ``keep`` connected to ``vertex`` through edges between kept vertices."""
    n = len(keep)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = e[keep[e].all(axis=1)]
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, label = csgraph.connected_components(g, directed=False)
    return keep & (label == label[vertex])


def _nearest(V: np.ndarray, point: np.ndarray, among: np.ndarray | None = None) -> int:
    ids = np.arange(len(V)) if among is None else np.flatnonzero(among)
    return int(ids[np.argmin(np.linalg.norm(V[ids] - point, axis=1))])


def _loops(V: np.ndarray, F: np.ndarray) -> list[np.ndarray]:
    """The vertex ids of each border loop, longest first."""
    from proxygrid.topology import border_edges, border_loops

    E = border_edges(F, len(V))
    if len(E) == 0:
        return []
    label, lengths = border_loops(V, E)
    labels = np.unique(label)
    return [np.unique(E[label == k]) for k in labels[np.argsort(-lengths[labels], kind="stable")]]


def _largest_piece(F: np.ndarray) -> np.ndarray:
    """The faces of the largest piece (connected through manifold edges)."""
    from proxygrid.topology import face_adjacency, manifold_pieces

    _, label = manifold_pieces(face_adjacency(F), len(F))
    return F[label == np.argmax(np.bincount(label))]


def _top(values: np.ndarray, among: np.ndarray) -> int:
    """The vertex of largest value among the marked ones."""
    return int(np.flatnonzero(among)[np.argmax(values[among])])


def _taller_ear(V: np.ndarray, F: np.ndarray, top: int) -> tuple[np.ndarray, int]:
    """The bunny's taller ear (bool (n,)) and the other ear's tip, by descending {y > t}."""
    H = np.ptp(V[:, 1])
    other, previous = None, None
    for k in range(1, 100):  # a loop over the levels of the descent
        keep = V[:, 1] > V[top, 1] - k * H / 100
        own = _component(F, keep, top)
        if other is not None and own[other]:
            return previous, other
        rest = keep & ~own
        if other is None and rest.any():
            other = _top(V[:, 1], rest)
        previous = own
    raise RuntimeError("study_truth: the bunny's ears never join")


def bunny_rules(mesh: Any) -> dict[str, int]:
    V, F = mesh.welded_vertices, mesh.welded_faces
    named = tr.bunny_sites(mesh)
    top = named["head top"]["vertex"]
    ear, other = _taller_ear(V, F, top)
    y = V[:, 1]
    low, high = y[ear].min(), y[top]
    mid = ear & (np.abs(y - 0.5 * (low + high)) < 0.05 * (high - low))
    base = ear & (y < low + 0.15 * (high - low))
    loops = _loops(V, F)
    off = ~np.isin(np.arange(len(V)), np.concatenate(loops))
    return {"head top": top, "back": named["back"]["vertex"], "ear": _nearest(V, V[mid].mean(axis=0)),
            "ear base": _nearest(V, V[base].mean(axis=0)), "second ear": other,
            "base hole": _nearest(V, V[loops[0]].mean(axis=0), off),
            "base": _nearest(V, V[np.concatenate(loops)].mean(axis=0), off)}


def spot_rules(mesh: Any) -> dict[str, int]:
    V, F = mesh.welded_vertices, mesh.welded_faces
    hoof = int(np.argmin(V[:, 1]))
    leg = _component(F, V[:, 1] < V[hoof, 1] + np.ptp(V[:, 1]) / 8, hoof)
    return {"horn": int(np.argmax(V[:, 1])), "ear": int(np.argmax(V[:, 0])), "snout": int(np.argmin(V[:, 2])),
            "tail": int(np.argmax(V[:, 2])), "hoof": hoof, "leg": _top(V[:, 0], leg),
            "back": tr.bunny_sites(mesh)["back"]["vertex"]}


def suzanne_rules(mesh: Any) -> dict[str, int]:
    V, F = mesh.welded_vertices, mesh.welded_faces
    x = V[:, 0]
    tip = int(np.argmax(x))
    xc = 0.5 * (x.min() + x.max())
    ear = _component(F, x > xc + 0.6 * (x[tip] - xc), tip)
    centroid = V.mean(axis=0)
    nose = (np.abs(x - xc) < 0.01 * np.ptp(x)) & (V[:, 1] < centroid[1])
    head = _largest_piece(F)
    loops = _loops(V, head)
    return {"ear": tip, "ear base": _nearest(V, centroid, ear), "nose": _top(V[:, 2], nose),
            "eye rim": _nearest(V, V[loops[0]].mean(axis=0), np.isin(np.arange(len(V)), head)),
            "head top": int(np.argmax(V[:, 1])), "chin": int(np.argmin(V[:, 1])), "back": int(np.argmin(V[:, 2]))}


def teapot_rules(mesh: Any) -> dict[str, int]:
    V, F = mesh.welded_vertices, mesh.welded_faces
    loops = _loops(V, F)
    centres = np.array([V[ids].mean(axis=0) for ids in loops])  # a loop over the few border loops
    behind = np.flatnonzero(centres[:, 0] < 0)
    joint = behind[np.argmax(centres[behind, 1])]
    end, start = np.argsort(-centres[:, 0])[:2]
    rim = loops[0]
    return {"handle": int(np.argmin(V[:, 0])), "handle joint": _nearest(V, centres[joint]),
            "spout tip": int(loops[end][np.argmax(V[loops[end], 0])]),
            "spout": _nearest(V, 0.5 * (centres[end] + centres[start])),
            "rim": int(rim[np.argmax(V[rim, 2])]), "lid knob": int(np.argmax(V[:, 1])),
            "body": int(np.argmax(V[:, 2])), "bottom": int(np.argmin(V[:, 1]))}


RULES = {"bunny": bunny_rules, "spot": spot_rules, "suzanne": suzanne_rules, "teapot": teapot_rules}


def random_vertices(V: np.ndarray, F: np.ndarray, k: int = 2, seed: int = SEED) -> list[int]:
    """The first corners of k faces drawn with probability by area (seeded)."""
    t = V[F]
    area = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    faces = np.random.default_rng(seed).choice(len(F), size=k, replace=False, p=area / area.sum())
    return [int(F[f, 0]) for f in faces]


def load(key: str) -> Any:
    import proxygrid as pg

    return pg.load_mesh(MESHES / MESH_FILES[key])


def mesh_sites(key: str, mesh: Any, scale: float = 1.0) -> list[Site]:
    """The sites of one mesh (the module docstring's rules), in order: the named, then the random."""
    V, F = mesh.welded_vertices, mesh.welded_faces
    R = scale * math.sqrt(AREA_FRACTION * tr.surface_area(V, F) / math.pi)
    normals = tr.outward_normals(V, F)
    chosen = RULES[key](mesh)
    chosen.update({f"random {k + 1}": i for k, i in enumerate(random_vertices(V, F))})
    rule = RULES[key].__name__ if scale == 1 else f"{RULES[key].__name__}, radius x {scale:g}"
    return [Site(key, name, i, rule, V[i].copy(), -normals[i], R / 3, R) for name, i in chosen.items()]


# ------------------------------------------------------------------ the evidence
def _unique_edges(faces: np.ndarray, n: int) -> np.ndarray:
    """(e, 2) the edges of a triangulation over n vertices, each once."""
    from proxygrid.topology import edge_keys

    keys = np.unique(edge_keys(faces.ravel(), np.roll(faces, -1, axis=1).ravel(), n))
    return np.column_stack([keys // n, keys % n])


def region_topology(V: np.ndarray, F: np.ndarray, center: np.ndarray, radius: float) -> dict:
    """The reference's region (the piece under the force cut at the sphere) and its border loops: on the
    sphere (holding a cut point), inside it (none), with an open border of the mesh (an edge between
    two inside vertices); its Euler characteristic; a tube has more than one loop on the sphere; the
    radius over the piece's median edge length."""
    from proxygrid.topology import border_edges, border_loops

    verts, P = tr.piece_under(V, F, center, radius)
    X, Pc, keep = tr.cut_at_sphere(V[verts], P, center, radius)
    n_in = int((keep >= 0).sum())
    E = border_edges(Pc, len(X)).reshape(-1, 2)
    label = border_loops(X, E)[0] if len(E) else np.zeros(0, int)
    labels, inverse = np.unique(label, return_inverse=True)
    on, rim = np.zeros(len(labels), bool), np.zeros(len(labels), bool)
    np.logical_or.at(on, inverse.ravel(), (E >= n_in).any(axis=1))
    np.logical_or.at(rim, inverse.ravel(), (E < n_in).all(axis=1))
    e = _unique_edges(P, len(verts))
    edge = float(np.median(np.linalg.norm(V[verts[e[:, 0]]] - V[verts[e[:, 1]]], axis=1)))
    return dict(piece_vertices=len(verts), cut_vertices=len(X), loops=len(labels), sphere_loops=int(on.sum()),
                inner_loops=int((~on).sum()), open_loops=int(rim.sum()), tube=bool(on.sum() > 1),
                euler=int(np.unique(Pc).size - len(_unique_edges(Pc, len(X))) + len(Pc)),
                edges_per_radius=radius / edge)


def reference(mesh: Any, site: Site) -> tuple[tr.Truth, dict]:
    """The reference at a site and its record."""
    ref = tr.truth(mesh, site.center, site.direction, 1.0, site.force_radius, site.deform_radius,
                   levels=site.levels, method="p2")
    peak = abs(ref.peak)
    return ref, dict(peak=ref.peak, peaks=ref.peaks.tolist(), rate=ref.rate, order_used=ref.order_used,
                     asymptotic=ref.asymptotic, uncertainty=ref.uncertainty,
                     relative_uncertainty=ref.relative_uncertainty, field_uncertainty=ref.field_uncertainty,
                     field_relative_uncertainty=ref.field_uncertainty / peak if peak else math.inf,
                     moving=len(ref.vertices), peak_vertex=ref.peak_vertex, levels=list(ref.levels),
                     unknowns=ref.sizes[-1]["unknowns"], sizes=ref.sizes, seconds=ref.total_seconds)


def _grid_under(report: Any, vertex: int) -> Any:
    """The grid of the piece holding ``vertex`` (None: that piece had none)."""
    for g in report.grids:  # a loop over the few grids
        pos = np.searchsorted(g.piece.vertices, vertex)
        if pos < len(g.piece.vertices) and g.piece.vertices[pos] == vertex:
            return g
    return None


def run_one(mesh: Any, site: Site, ref: tr.Truth, projection: str, resolution: int) -> dict:
    """One timed `proxygrid.deform` at a site: its errors against the reference and its grid's evidence."""
    import proxygrid as pg

    report = pg.DeformReport()
    force = pg.Force(site.center, site.direction, 1.0, site.force_radius, site.deform_radius)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always", pg.ProxygridWarning)
        moved = pg.deform(mesh, [force], resolution=resolution, projection=projection, report=report)
    seconds = time.perf_counter() - t0
    e = errors_against(along(welded_displacement(mesh, moved), site.direction), ref.vertices, ref.extrapolated,
                       ref.peak)
    out = dict(projection=projection, resolution=resolution, peak=e["peak_error"], field=e["field_error"],
               seconds=seconds,
               grids=len(report.grids), method=None, active=0, disc=math.nan, active_over_disc=math.nan,
               scale_ratio=math.nan, scale_spread=math.nan, warnings=list(report.warnings),
               followed=list(report.followed))
    g = _grid_under(report, site.vertex)
    if g is not None:
        active = int(g.active.sum())
        disc = math.pi * (site.deform_radius / g.h) ** 2
        inv = g.metric.inv_area[g.active] if g.metric is not None and active else np.ones(1)
        p5, p95 = np.quantile(inv, [0.05, 0.95])
        out.update(method=g.method, active=active, disc=disc, active_over_disc=active / disc,
                   scale_ratio=float(inv.max() / inv.min()), scale_spread=float(p95 / p5))
    return out


# ------------------------------------------------------------------ the verdict
def classify(runs: Sequence[dict], topology: dict, ref: dict, requested: str) -> dict:
    """The must-show verdict of one site and map, and the evidence beside it.

    Parameters
    ----------
    runs : list of dict
        Of `run_one`: ``resolution``, ``peak``, ``field``, ``method``, ``scale_ratio``, ``scale_spread``,
        ``active_over_disc``.
    topology, ref : dict
        Of `region_topology` and `reference`.
    requested : str
        The map asked for.

    Returns
    -------
    dict : ``status`` ("ok", "fallback", "fails"), ``failing`` (targets missed), ``fallback``, ``evidence``.
    """
    by = {r["resolution"]: r for r in runs}
    failing = []
    if 65 in by:
        if abs(by[65]["peak"]) > PEAK_65:
            failing.append("peak65")
        if by[65]["field"] > FIELD_65:
            failing.append("field65")
        if 129 in by and (abs(by[129]["peak"]) > abs(by[65]["peak"]) + ref["relative_uncertainty"]
                          or by[129]["field"] > by[65]["field"] + ref["field_relative_uncertainty"]):
            failing.append("129>65")
    if 33 in by and abs(by[33]["peak"]) > PEAK_33:
        failing.append("peak33")
    used = {r["resolution"]: r["method"] for r in runs if r["method"] != requested}
    evidence = [f"{'not solved' if m is None else 'fallback to ' + m} at "
                + ", ".join(str(n) for n in sorted(used) if used[n] == m) for m in dict.fromkeys(used.values())]
    if topology["sphere_loops"] > 1:
        evidence.append(f"tube: {topology['sphere_loops']} loops on the sphere")
    if topology["open_loops"]:
        evidence.append(f"open border inside ({topology['open_loops']} loop(s), {topology['inner_loops']} whole)")
    scale = [(r["scale_ratio"], r["scale_spread"]) for r in runs if np.isfinite(r["scale_ratio"])]
    if scale and max(scale)[0] > SCALE_LIMIT:
        evidence.append(f"scale ratio {max(scale)[0]:.1f} > {SCALE_LIMIT:g} (5-95 %: {max(scale)[1]:.1f})")
    ratios = [r["active_over_disc"] for r in runs if np.isfinite(r["active_over_disc"])]
    if ratios and not ACTIVE_BAND[0] <= ratios[-1] <= ACTIVE_BAND[1]:
        evidence.append(f"active/disc {ratios[-1]:.2f}")
    if not ref["asymptotic"]:
        evidence.append("reference not asymptotic")
    if ref["relative_uncertainty"] > REFERENCE_LIMIT:
        evidence.append(f"reference +-{100 * ref['relative_uncertainty']:.1f} %")
    if topology.get("edges_per_radius", math.inf) < COARSE_LIMIT:
        evidence.append(f"R / median edge {topology['edges_per_radius']:.1f}")
    if any(r.get("warnings") for r in runs):
        evidence.append(f"{max(len(r['warnings']) for r in runs)} warning(s)")
    status = "fallback" if used else ("fails" if failing else "ok")
    return dict(status=status, failing=failing, fallback=bool(used), evidence=evidence)


# ------------------------------------------------------------------ the study
def study_site(mesh: Any, site: Site, projections: Sequence[str], resolutions: Sequence[int],
               deep: bool = True) -> dict:
    """One site's record: where, its region's topology, its reference, every run and the verdicts."""
    topo = region_topology(mesh.welded_vertices, mesh.welded_faces, site.center, site.deform_radius)
    if deep and 4 ** (len(LEVELS) + 1) * topo["cut_vertices"] <= DEEP_UNKNOWNS:
        site.levels = (*LEVELS, len(LEVELS))
    record = dict(mesh=site.mesh, site=site.name, vertex=site.vertex, rule=site.rule, center=site.center.tolist(),
                  direction=site.direction.tolist(), force_radius=site.force_radius,
                  deform_radius=site.deform_radius, topology=topo, skipped=None)
    estimate = 4 ** (max(site.levels) + 1) * topo["cut_vertices"]
    if estimate > MAX_UNKNOWNS:
        record["skipped"] = f"about {estimate:,} unknowns at level {max(site.levels)} (> {MAX_UNKNOWNS:,})"
        return record
    ref, info = reference(mesh, site)
    runs = [run_one(mesh, site, ref, p, n) for p in projections for n in resolutions]
    verdicts = {p: classify([r for r in runs if r["projection"] == p], topo, info, p) for p in projections}
    record.update(reference=info, runs=runs, verdicts=verdicts)
    said = ", ".join(f"{p} {v['status']}" for p, v in verdicts.items())
    print(f"  {site.mesh} / {site.name}: vertex {site.vertex}, reference {info['peak']:.4e} "
          f"(+-{100 * info['relative_uncertainty']:.2f} %, {info['seconds']:.1f} s); {said}", flush=True)
    return record


def chosen_sites(quick: bool, meshes: Sequence[str] | None, names: Sequence[str] | None) -> list:
    """(mesh, site) for the sites to run, in order."""
    out = []
    for key in [k for k in MESH_FILES if meshes is None or k in meshes]:  # a loop over the meshes
        scales = {s: n for m, n, s in QUICK if m == key} if quick else {1.0: None}
        mesh = load(key) if scales else None
        for scale, only in scales.items():
            out += [(mesh, site) for site in mesh_sites(key, mesh, scale)
                    if only in (None, site.name) and (names is None or site.name in names)]
    return out


def run(quick: bool = False, meshes=None, sites=None, projections=None, resolutions=None) -> dict:
    """The study: every chosen site's record, and the settings and wall time."""
    from proxygrid.registry import projection_names

    projections = list(projections or (("conformal",) if quick else projection_names()))
    resolutions = list(resolutions or ((33, 65) if quick else RESOLUTIONS))
    t0 = time.perf_counter()
    records = [study_site(mesh, site, projections, resolutions, deep=not quick)
               for mesh, site in chosen_sites(quick, meshes, sites)]
    return dict(quick=quick, projections=projections, resolutions=resolutions, sites=records,
                seconds=time.perf_counter() - t0)


# ------------------------------------------------------------------ output
def _pct(x: float) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{100 * x:+.2f}"


def _used(runs: list[dict], requested: str) -> str:
    other = {r["resolution"]: r["method"] or "none" for r in runs if r["method"] != requested}
    return "; ".join(f"{m} ({', '.join(str(n) for n, k in other.items() if k == m)})"
                     for m in dict.fromkeys(other.values())) or "-"


def _site_rows(results: dict) -> list[str]:
    rows = ["| mesh | site | vertex | moving | R/edge | loops sphere/inside/open | Euler | levels | reference peak "
            "| rate | +- % | unknowns | s |", "|---|---|---:|---:|---:|---|---:|---|---:|---:|---:|---:|---:|"]
    for rec in results["sites"]:  # a loop over the sites
        t, ref = rec["topology"], rec.get("reference")
        head = (f"| {rec['mesh']} | {rec['site']} | {rec['vertex']} | {ref['moving'] if ref else '-'} | "
                f"{t['edges_per_radius']:.1f} | {t['sphere_loops']}/{t['inner_loops']}/{t['open_loops']} | "
                f"{t['euler']} | ")
        if ref is None:
            rows.append(head + f"not solved: {rec['skipped']} | | | | | |")
            continue
        rate = f"{ref['rate']:.2f}" + ("" if ref["asymptotic"] else " (n.a.)")
        rows.append(head + f"{ref['levels'][0]}..{ref['levels'][-1]} | {ref['peak']:.4e} | {rate} | "
                    f"{100 * ref['relative_uncertainty']:.2f} | {ref['unknowns']:,} | {ref['seconds']:.1f} |")
    return rows


def _run_rows(results: dict) -> list[str]:
    res = results["resolutions"]
    rows = ["| mesh | site | map | used | grids | " + " | ".join(f"peak {n}" for n in res) + " | "
            + " | ".join(f"field {n}" for n in res) + " | active/disc | scale max/min (5-95 %) | tube | verdict |",
            "|---|---|---|---|---:|" + "---:|" * (2 * len(res)) + "---:|---:|---|---|"]
    for rec in results["sites"]:
        for p, v in rec.get("verdicts", {}).items():
            runs = sorted((r for r in rec["runs"] if r["projection"] == p), key=lambda r: r["resolution"])
            last = runs[-1]
            verdict = v["status"] if not v["failing"] else f"{v['status']}: {', '.join(v['failing'])}"
            tube = f"yes ({rec['topology']['sphere_loops']})" if rec["topology"]["tube"] else "-"
            rows.append(f"| {rec['mesh']} | {rec['site']} | {p} | {_used(runs, p)} | {last['grids']} | "
                        + " | ".join(_pct(r["peak"]) for r in runs) + " | "
                        + " | ".join(_pct(r["field"]).lstrip("+") for r in runs)
                        + f" | {last['active_over_disc']:.2f} | {last['scale_ratio']:.4g} "
                        f"({last['scale_spread']:.3g}) | {tube} | {verdict} |")
    return rows


def markdown(results: dict) -> str:
    """The study's tables and the list of (site, map) pairs that miss the must-show, as Markdown."""
    pairs = [(rec, p, v) for rec in results["sites"] for p, v in rec.get("verdicts", {}).items()]
    clean = [x for x in pairs if not x[2]["fallback"]]
    ok = sum(1 for x in clean if not x[2]["failing"])
    settings = (f"{len(results['sites'])} sites, maps {', '.join(results['projections'])}, nodes "
                f"{', '.join(map(str, results['resolutions']))}: {results['seconds'] / 60:.1f} min")
    lines = [f"`python -m benchmarks.study_truth{' --quick' if results['quick'] else ''}` ({settings}).", "",
             "### Sites and their references", "", *_site_rows(results), "",
             "### proxygrid against the reference", "",
             "Peak error: proxygrid's peak over the reference's, minus 1; field error: the largest difference "
             "on the vertices that move, over the reference's peak (both %). active/disc, scale: of the finest "
             "run.", "", *_run_rows(results), "",
             f"{ok} of {len(clean)} (site, map) pairs without fallback meet the must-show "
             f"({len(pairs) - len(clean)} fell back at some resolution).", "",
             "### Missing the must-show, with the evidence", ""]
    for rec, p, v in pairs:
        if v["status"] != "ok":
            lines.append(f"- {rec['mesh']} / {rec['site']} / {p}: {', '.join(v['failing']) or 'targets met'} "
                         f"({v['status']}). Evidence: {'; '.join(v['evidence']) or 'no flag raised'}.")
    lines += [f"- {rec['mesh']} / {rec['site']}: not solved ({rec['skipped']})." for rec in results["sites"]
              if rec["skipped"]]
    return "\n".join(lines) + "\n"


def _panel(ax, plt, recs: list[dict], key: str, resolutions: Sequence[int]) -> None:
    for k, rec in enumerate(recs):  # a loop over the sites
        for j, p in enumerate(rec["verdicts"]):
            runs = sorted((r for r in rec["runs"] if r["projection"] == p), key=lambda r: r["resolution"])
            ax.plot([r["resolution"] for r in runs], np.maximum([abs(r["peak"]) for r in runs], 1e-5),
                    STYLES.get(p, ":"), color=plt.cm.tab10(k % 10), marker="o", ms=3,
                    label=rec["site"] if j == 0 else None)
    for level in (PEAK_65, PEAK_33):
        ax.axhline(level, color="k", lw=0.6, ls=":")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xticks(list(resolutions), [str(n) for n in resolutions])
    ax.set(xlabel="nodes per side", ylabel="|peak error|")
    ax.set_title(f"{key} (solid conformal, -- planar, -. boundary-first)", fontsize=8)
    ax.legend(fontsize=6, ncol=2)


def plot(results: dict, path: Path) -> Path | None:
    """|peak error| against resolution: a panel per mesh, a line per site and map (written atomically)."""
    from proxygrid.io.atomic import write_atomic_path

    from ._common import pyplot, save_figure

    plt = pyplot()
    if plt is None:
        print("  note: matplotlib not installed: no plot")
        return None
    solved = [r for r in results["sites"] if r.get("runs")]
    meshes = list(dict.fromkeys(r["mesh"] for r in solved))
    cols = min(2, max(1, len(meshes)))
    rows = max(1, math.ceil(len(meshes) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 4.5 * rows), squeeze=False)
    for ax, key in zip(axes.flat, meshes, strict=False):  # a loop over the panels
        _panel(ax, plt, [r for r in solved if r["mesh"] == key], key, results["resolutions"])
    for ax in list(axes.flat)[len(meshes):]:
        ax.set_visible(False)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with write_atomic_path(Path(path)) as tmp:
        save_figure(fig, tmp)
    return Path(path)


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically (a temporary file, then os.replace)."""
    from proxygrid.io.atomic import write_atomic

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), lambda fh: fh.write(text.encode()))


def main(argv: Sequence[str] | None = None) -> int:
    from proxygrid.registry import projection_names

    from .__main__ import _jsonable

    p = argparse.ArgumentParser(prog="python -m benchmarks.study_truth", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="two small sites, 33 and 65 nodes, conformal only")
    p.add_argument("--meshes", nargs="+", choices=list(MESH_FILES), help="only these meshes")
    p.add_argument("--sites", nargs="+", metavar="NAME", help="only the sites of these names")
    p.add_argument("--resolutions", type=int, nargs="+", help="nodes per side (default 33 65 129)")
    p.add_argument("--projections", nargs="+", choices=list(projection_names()), help="default: all")
    p.add_argument("--json", type=Path, metavar="FILE", help="write every number as JSON")
    p.add_argument("--markdown", type=Path, metavar="FILE", help="write the tables as Markdown")
    p.add_argument("--plot", type=Path, nargs="?", const=DEFAULT_PLOT, metavar="FILE",
                   help=f"plot |peak error| against resolution (default {DEFAULT_PLOT.relative_to(ROOT)})")
    args = p.parse_args(argv)
    print(f"study_truth ({'quick' if args.quick else 'full'}):", flush=True)
    results = run(args.quick, args.meshes, args.sites, args.projections, args.resolutions)
    text = markdown(results)
    print("\n" + text + f"\n{results['seconds']:.0f} s")
    if args.json:
        write_text(args.json, json.dumps(_jsonable(results), indent=1))
    if args.markdown:
        write_text(args.markdown, text)
    if args.plot:
        plot(results, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
