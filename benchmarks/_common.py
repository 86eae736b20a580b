"""What the studies share: timing, tables, CSV, plots (matplotlib, imported lazily) and test meshes."""

from __future__ import annotations

import csv
import functools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / ".." / "shared" / "meshes"
BUNNY = MESHES / "stanford-bunny.obj"


@dataclass
class StudyResult:
    """One study's outcome: its tables (rows of plain values), the figures written and key numbers.

    ``key`` holds the few numbers that docs/benchmarks.md quotes and the suite's test checks for sanity.
    """

    name: str
    title: str
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    key: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    skipped: str | None = None
    seconds: float = 0.0

    def add_plot(self, draw: Callable[[Any], Path]) -> None:
        """Draw with matplotlib's pyplot (``draw(plt)`` returns the file written), or note that
        matplotlib is missing."""
        plt = pyplot()
        if plt is None:
            self.notes.append("matplotlib not installed: no plot")
        else:
            self.files.append(draw(plt))


# ------------------------------------------------------------------ timing
def best_of(fn: Callable[[], Any], repeat: int = 3, budget: float = 2.0,
            seconds: Callable[[Any], float] | None = None) -> tuple[float, Any]:
    """(least wall time of up to ``repeat`` calls, the result of that fastest call, so timings it
    carries inside match); stops early past ``budget`` s. With ``seconds``, a call's time is the one
    it reports in its result (for a call that also times something else after the part measured)."""
    best, out, spent = math.inf, None, 0.0
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        result = fn()
        dt = time.perf_counter() - t0 if seconds is None else seconds(result)
        if dt < best:
            best, out = dt, result
        spent += dt
        if spent > budget:
            break
    return best, out


# ---------------------------------------------------------------- numbers
def orders(errors: Sequence[float], sizes: Sequence[float]) -> list[float]:
    """Observed orders between successive entries: log(e_i / e_{i+1}) / log(s_i / s_{i+1}), s a step size.

    The first entry is NaN (no predecessor)."""
    out = [math.nan]
    for i in range(1, len(errors)):
        e0, e1, s0, s1 = errors[i - 1], errors[i], sizes[i - 1], sizes[i]
        ok = e0 > 0 and e1 > 0 and s0 != s1
        out.append(math.log(e0 / e1) / math.log(s0 / s1) if ok else math.nan)
    return out


def fitted_order(errors: Sequence[float], sizes: Sequence[float]) -> float:
    """The least-squares slope of log(error) against log(step size)."""
    e, s = np.asarray(errors, float), np.asarray(sizes, float)
    ok = e > 0
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)[0])


# ----------------------------------------------------------------- output
def _fmt(value: Any, spec: str | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if spec:
        return format(value, spec)
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def print_table(title: str, rows: list[dict[str, Any]], columns: Sequence[str] | None = None,
                formats: dict[str, str] | None = None) -> None:
    """Print rows as an aligned text table under a title."""
    formats = formats or {}
    if not rows:
        print(f"\n{title}\n  (no rows)")
        return
    cols = list(columns) if columns else list(rows[0])
    cells = [[_fmt(r.get(c), formats.get(c)) for c in cols] for r in rows]
    width = [max(len(c), *(len(row[k]) for row in cells)) for k, c in enumerate(cols)]
    print(f"\n{title}")
    print("  " + "  ".join(c.rjust(w) for c, w in zip(cols, width, strict=True)))
    for row in cells:
        print("  " + "  ".join(x.rjust(w) for x, w in zip(row, width, strict=True)))


def write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Write rows (dicts with the same keys, in order of first appearance) as CSV."""
    keys: list[str] = []
    for r in rows:
        keys.extend(k for k in r if k not in keys)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return path


def pyplot():
    """matplotlib.pyplot on the Agg backend, or None when matplotlib is not installed."""
    try:
        import matplotlib
    except ImportError:
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 80, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def plot_ms(plt, x, series, xlabel: str, path: Path) -> Path:
    """A log-log plot of times against region vertices: ``series`` (label, style, values)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for label, style, values in series:
        ax.plot(x, values, style, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ms (best of 3)")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def save_figure(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


# ----------------------------------------------------------------- meshes
def lattice(spacing: float, half: float, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat regular lattice in z = 0 with vertices on (i spacing, j spacing), |x|, |y| <= half."""
    k = int(round(half / spacing))
    x = np.arange(-k, k + 1) * spacing
    X, Y = np.meshgrid(x, x, indexing="ij")
    n = x.size
    V = np.c_[X.ravel(), Y.ravel(), np.full(n * n, z)]
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.r_[np.c_[a, b, c], np.c_[a, c, d]]


def random_sheet(n_points: int, half: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A randomly triangulated flat square sheet: a jittered lattice of about ``n_points``, Delaunay."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    k = int(np.sqrt(n_points))
    g = np.linspace(-half, half, k)
    X, Y = np.meshgrid(g, g, indexing="ij")
    pts = np.c_[X.ravel(), Y.ravel()]
    jitter = rng.uniform(-0.35, 0.35, pts.shape) * (g[1] - g[0])
    border = (np.abs(pts) >= half - 1e-12).any(axis=1)
    pts[~border] += jitter[~border]
    tri = Delaunay(pts)
    return np.c_[pts, np.zeros(len(pts))], tri.simplices.astype(np.int64)


def have_bunny() -> bool:
    return BUNNY.exists()


@functools.lru_cache(maxsize=4)
def bunny(level: int = 0):
    """The Stanford bunny (welded) midpoint-subdivided ``level`` times, as a proxygrid Mesh."""
    import trimesh

    import proxygrid as pg

    base = pg.load_mesh(BUNNY)
    v, f = base.welded_vertices, base.welded_faces
    for _ in range(level):
        v, f = trimesh.remesh.subdivide(v, f)
    return pg.load_mesh((v, f), name=f"bunny-sub{level}")


@functools.lru_cache(maxsize=4)
def sphere(subdivisions: int, radius: float = 1.0):
    """An icosphere (10 * 4^s + 2 vertices) as a proxygrid Mesh."""
    import trimesh

    import proxygrid as pg

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return pg.load_mesh((np.asarray(s.vertices), np.asarray(s.faces)), name=f"sphere-{subdivisions}")


def surface_area(vertices: np.ndarray, faces: np.ndarray) -> float:
    t = vertices[faces]
    return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())


def bunny_force_site():
    """The site of benchmarks.scene_fps: the top of the bunny's head, pushed down, with a deformation
    radius covering about 5 % of the surface: (center, direction, deformation radius)."""
    m = bunny(0)
    V = m.welded_vertices
    area = surface_area(V, m.welded_faces)
    radius = float(np.sqrt(0.05 * area / np.pi))
    center = V[np.argmax(V[:, 1])]
    return center, np.array([0.0, -1.0, 0.0]), radius


@functools.lru_cache(maxsize=1)
def bunny_flat_site(candidates: int = 300, seed: int = 0):
    """The flattest of ``candidates`` seeded bunny vertices at the radius of ``bunny_force_site`` (the
    smallest spread off the fitted plane), pushed inward along that plane's normal: (center,
    direction, deformation radius). It lies on the bunny's back."""
    from proxygrid.pipeline.select import prepared

    m = bunny(0)
    V = m.welded_vertices
    tree = prepared(m).tree
    radius = bunny_force_site()[2]
    rng = np.random.default_rng(seed)
    best = (math.inf, 0, np.zeros(3))
    for i in rng.choice(len(V), size=candidates, replace=False):
        P = V[tree.query_ball_point(V[i], radius)]
        P = P - P.mean(axis=0)
        _, s, vt = np.linalg.svd(P, full_matrices=False)
        spread = s[2] / math.sqrt(len(P))
        if spread < best[0]:
            best = (spread, int(i), vt[2])
    _, i, normal = best
    if normal @ (V[i] - V.mean(axis=0)) > 0:  # outward: push against it
        normal = -normal
    return V[i].copy(), normal, radius


# ----------------------------------------------------------------- against the grid-free reference
def welded_displacement(mesh, moved: np.ndarray) -> np.ndarray:
    """(w, 3) the displacement of the welded vertices from ``deform``'s output (in the file's numbering)."""
    out = np.zeros((len(mesh.welded_vertices), 3))
    out[mesh.weld_index] = np.asarray(moved) - mesh.vertices
    return out


def along(displacement: np.ndarray, direction) -> np.ndarray:
    """The displacement's component along the unit ``direction``: the plate's w (the load is
    magnitude times direction, so this component solves the scalar plate and the others vanish)."""
    d = np.asarray(direction, float)
    return np.asarray(displacement) @ (d / np.linalg.norm(d))


def errors_against(w: np.ndarray, ids: np.ndarray, ref_w: np.ndarray, ref_peak: float | None = None) -> dict:
    """A field's error against a reference on the vertices ``ids`` (the region's, where the reference
    is ``ref_w``): ``peak_error`` its value of largest magnitude over the reference's, minus 1, and
    ``field_error`` the largest |w - ref_w| over the reference's peak (``ref_peak``, by default the
    reference's value of largest magnitude on those vertices), as `benchmarks.truth.proxygrid_error`."""
    on = np.asarray(w)[ids]
    ref_w = np.asarray(ref_w, float)
    peak = signed_peak(ref_w) if ref_peak is None else float(ref_peak)
    return {"peak_error": signed_peak(on) / peak - 1.0, "field_error": float(np.max(np.abs(on - ref_w)) / abs(peak))}


def signed_peak(values: np.ndarray) -> float:
    """The value of largest magnitude, with its sign (0 for none)."""
    values = np.asarray(values)
    return float(values[np.argmax(np.abs(values))]) if values.size else 0.0


@functools.lru_cache(maxsize=4)
def bunny_truth(site: str, levels: tuple[int, ...]):
    """`benchmarks.truth.truth` on the bunny (no subdivision) at "back" (`bunny_flat_site`) or "ear
    tip" (`bunny_force_site`), magnitude 1, force radius a third of the deformation radius, along the
    site's own direction (which only names the component w: the same vertices, centers and radii as
    `benchmarks.truth.bunny_sites`'s "back" and "head top"). Cached: studies 5 and 7 share it."""
    from .truth import truth

    center, direction, radius = {"back": bunny_flat_site, "ear tip": bunny_force_site}[site]()
    return truth(bunny(0), center, direction, 1.0, radius / 3, radius, levels=levels)


def truth_levels(quick: bool) -> tuple[int, ...]:
    """The reference's subdivision levels: (0, 1, 2), or (0, 1) in quick mode (no observed order: the
    extrapolation at the nominal order, its uncertainty twice the last change)."""
    return (0, 1) if quick else (0, 1, 2)
