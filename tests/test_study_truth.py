"""The study of proxygrid against the grid-free reference (benchmarks/study_truth.py, issue 28): its
sites are the documented ones and always the same, its region evidence tells a disc from a tube and a
hole, its verdict flags what it should, and its quick mode runs and writes every number."""

import importlib.util
import json
import math

import numpy as np
import pytest

from benchmarks import study_truth as st
from benchmarks import truth as tr

HAVE_MESHES = all((st.MESHES / f).exists() for f in st.MESH_FILES.values())
needs_meshes = pytest.mark.skipif(not HAVE_MESHES, reason="the shared meshes are not there")


# ------------------------------------------------------------------ sites
@needs_meshes
def test_the_sites_are_the_documented_ones_and_always_the_same():
    bunny = st.load("bunny")
    first, again = st.mesh_sites("bunny", bunny), st.mesh_sites("bunny", bunny)
    assert [(s.name, s.vertex) for s in first] == [(s.name, s.vertex) for s in again]
    by = {s.name: s for s in first}
    assert by["head top"].vertex == 22820 == int(np.argmax(bunny.welded_vertices[:, 1]))
    assert by["back"].vertex == tr.bunny_sites(bunny)["back"]["vertex"]
    R = math.sqrt(0.05 * tr.surface_area(bunny.welded_vertices, bunny.welded_faces) / math.pi)
    assert by["back"].deform_radius == pytest.approx(R) and by["back"].force_radius == pytest.approx(R / 3)
    normal = tr.outward_normals(bunny.welded_vertices, bunny.welded_faces)[22820]
    assert np.allclose(by["head top"].direction, -normal)
    # the ear lies between the ear base and the head top, the second ear is the other ear's tip
    y = bunny.welded_vertices[:, 1]
    assert y[by["ear base"].vertex] < y[by["ear"].vertex] < y[22820]
    assert y[by["second ear"].vertex] > 0.17 and by["second ear"].center[2] < -0.04
    assert by["base hole"].center[1] < 0.045  # on the base, by its holes
    for key in st.MESH_FILES:
        sites = st.mesh_sites(key, st.load(key))
        assert len(sites) >= 8 and len({s.name for s in sites}) == len(sites), key


@needs_meshes
def test_the_teapot_and_suzanne_sites():
    teapot = {s.name: s for s in st.mesh_sites("teapot", st.load("teapot"))}
    assert teapot["handle"].center[0] == pytest.approx(-3.0)
    assert teapot["spout tip"].center[0] > 3.0 and teapot["lid knob"].center[1] == pytest.approx(3.15)
    suzanne = {s.name: s for s in st.mesh_sites("suzanne", st.load("suzanne"))}
    assert suzanne["ear"].center[0] == pytest.approx(-1.127, abs=1e-3)
    assert suzanne["nose"].center[0] == pytest.approx(-2.494, abs=1e-3)


# ------------------------------------------------------------------ region evidence
def _cylinder(n_around=48, n_along=40, radius=0.2, length=2.0):
    t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(-length / 2, length / 2, n_along)
    T, Z = np.meshgrid(t, z, indexing="ij")
    V = np.column_stack([radius * np.cos(T).ravel(), radius * np.sin(T).ravel(), Z.ravel()])
    idx = np.arange(n_around * n_along).reshape(n_around, n_along)
    nxt = np.roll(idx, -1, axis=0)
    a, b, c, d = idx[:, :-1].ravel(), nxt[:, :-1].ravel(), nxt[:, 1:].ravel(), idx[:, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def test_region_topology_tells_a_disc_a_tube_and_a_hole():
    V, F = tr.flat_sheet(900, 1.3, seed=0)
    disc = st.region_topology(V, F, np.zeros(3), 1.0)
    assert (disc["loops"], disc["sphere_loops"], disc["inner_loops"], disc["euler"], disc["tube"]) == (1, 1, 0, 1,
                                                                                                       False)
    # a hole: the faces near (0.4, 0) removed, wholly inside the sphere
    far = np.linalg.norm(V[F].mean(axis=1)[:, :2] - [0.4, 0.0], axis=1) > 0.2
    holed = st.region_topology(V, F[far], np.zeros(3), 1.0)
    assert (holed["sphere_loops"], holed["inner_loops"], holed["open_loops"], holed["euler"]) == (1, 1, 1, 0)
    # a tube whose whole circumference is inside the sphere, in its middle and at its open end
    V, F = _cylinder()
    tube = st.region_topology(V, F, V[20], 0.6)
    assert (tube["sphere_loops"], tube["inner_loops"], tube["euler"], tube["tube"]) == (2, 0, 0, True)
    end = st.region_topology(V, F, V[0], 0.6)
    assert (end["sphere_loops"], end["inner_loops"], end["open_loops"], end["euler"], end["tube"]) == (1, 1, 1, 0,
                                                                                                       False)
    assert tube["edges_per_radius"] == pytest.approx(0.6 / (2.0 / 39), rel=0.3)


# ------------------------------------------------------------------ the verdict
REF = dict(relative_uncertainty=0.001, field_relative_uncertainty=0.002, asymptotic=True)
DISC = dict(sphere_loops=1, inner_loops=0, open_loops=0)


def _runs(peaks, fields, method="conformal", scale=1.2, active=1.02):
    return [dict(resolution=n, peak=p, field=f, method=method if isinstance(method, str) else method[k],
                 scale_ratio=scale, scale_spread=scale / 2, active_over_disc=active)
            for k, (n, p, f) in enumerate(zip((33, 65, 129), peaks, fields, strict=True))]


def test_the_verdict_passes_a_good_site_and_names_each_missed_target():
    good = st.classify(_runs([0.05, -0.01, 0.005], [0.06, 0.02, 0.01]), DISC, REF, "conformal")
    assert good == dict(status="ok", failing=[], fallback=False, evidence=[])
    bad = st.classify(_runs([0.09, 0.03, 0.04], [0.1, 0.04, 0.02]), DISC, REF, "conformal")
    assert bad["status"] == "fails" and bad["failing"] == ["peak65", "field65", "129>65", "peak33"]
    # 129 worse than 65 only within the reference's own uncertainty is no failure
    close = st.classify(_runs([0.01, 0.002, -0.0025], [0.02, 0.004, 0.0055]), DISC, REF, "conformal")
    assert close["failing"] == []
    field_worse = st.classify(_runs([0.01, 0.002, 0.002], [0.02, 0.004, 0.0065]), DISC, REF, "conformal")
    assert field_worse["failing"] == ["129>65"]


def test_the_verdict_flags_a_fallback_a_tube_a_large_scale_ratio_and_a_weak_reference():
    runs = _runs([0.01, 0.001, 0.0005], [0.01, 0.002, 0.001], method=["mean-value", "conformal", None],
                 scale=5.5, active=1.6)
    tube = dict(sphere_loops=2, inner_loops=0, open_loops=1, edges_per_radius=2.5)
    ref = dict(relative_uncertainty=0.02, field_relative_uncertainty=0.02, asymptotic=False)
    v = st.classify(runs, tube, ref, "conformal")
    assert v["status"] == "fallback" and v["fallback"] and v["failing"] == []
    assert v["evidence"] == ["fallback to mean-value at 33", "not solved at 129", "tube: 2 loops on the sphere",
                             "open border inside (1 loop(s), 0 whole)", "scale ratio 5.5 > 4 (5-95 %: 2.8)",
                             "active/disc 1.60", "reference not asymptotic", "reference +-2.0 %",
                             "R / median edge 2.5"]
    # a map that folds at every resolution is one fallback, at each
    folds = st.classify(_runs([0.3, 0.2, 0.1], [0.3, 0.2, 0.1], method="mean-value"), DISC, REF, "conformal")
    assert folds["status"] == "fallback" and folds["evidence"][0] == "fallback to mean-value at 33, 65, 129"
    assert folds["failing"] == ["peak65", "field65", "peak33"]
    same = st.classify(_runs([0.01, 0.001, 0.0005], [0.01, 0.002, 0.001], method="planar"), DISC, REF, "planar")
    assert same["status"] == "ok"


# ------------------------------------------------------------------ the quick run
@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("study_truth")
    files = dict(json=out / "s.json", markdown=out / "s.md", plot=out / "s.png")
    args = ["--quick"] + [x for k, p in files.items() for x in (f"--{k}", str(p))]
    assert st.main(args) == 0
    return files, json.loads(files["json"].read_text())


@needs_meshes
def test_quick_mode_writes_every_field(quick):
    files, data = quick
    assert data["quick"] is True and data["projections"] == ["conformal"] and data["resolutions"] == [33, 65]
    assert [(s["mesh"], s["site"]) for s in data["sites"]] == [("bunny", "back"), ("spot", "back")]
    for rec in data["sites"]:
        assert {"vertex", "rule", "center", "direction", "force_radius", "deform_radius", "topology", "reference",
                "runs", "verdicts", "skipped"} <= set(rec)
        assert {"peak", "rate", "asymptotic", "uncertainty", "relative_uncertainty", "field_uncertainty",
                "seconds", "unknowns", "levels", "sizes"} <= set(rec["reference"])
        assert rec["reference"]["levels"] == [0, 1, 2]
        assert len(rec["runs"]) == 2
        for r in rec["runs"]:
            assert {"projection", "resolution", "peak", "field", "seconds", "grids", "method", "active", "disc",
                    "active_over_disc", "scale_ratio", "warnings"} <= set(r)
            assert r["method"] == "conformal" and r["grids"] == 1 and r["warnings"] == []
    text = files["markdown"].read_text()
    assert "| bunny | back | conformal | - | 1 |" in text and "2 of 2 (site, map) pairs" in text
    if importlib.util.find_spec("matplotlib"):
        assert files["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@needs_meshes
def test_quick_mode_numbers_on_the_bunny_back(quick):
    back = quick[1]["sites"][0]
    ref = back["reference"]
    assert back["deform_radius"] == pytest.approx(0.5 * 0.030155, rel=1e-3)
    assert ref["asymptotic"] and 1.5 < ref["rate"] < 2.6 and ref["relative_uncertainty"] < 0.001
    e33, e65 = back["runs"]
    assert abs(e65["peak"]) < 0.02 and e65["field"] < 0.03  # the must-show, at 65 nodes
    assert abs(e65["peak"]) < abs(e33["peak"]) < 0.02
    assert e33["peak"] == pytest.approx(0.0069, abs=0.002)
    assert 0.9 < e65["active_over_disc"] < 1.15 and 1.0 < e65["scale_ratio"] < 1.5
    assert back["verdicts"]["conformal"]["status"] == "ok"
    assert back["topology"]["tube"] is False and back["topology"]["euler"] == 1
