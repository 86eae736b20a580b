"""The benchmark suite's quick mode runs and its figures are sane (not their speed).

Runs ``python -m benchmarks --quick`` once (in process) into a temporary folder. Works without the
``bench`` extra: without matplotlib only the PNG checks are skipped, without libigl only study 5's.
"""

import importlib.util
import json
import math

import numpy as np
import pytest

from benchmarks.__main__ import main, run_suite

HAVE_MPL = importlib.util.find_spec("matplotlib") is not None
HAVE_IGL = importlib.util.find_spec("igl") is not None


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return run_suite(quick=True, out=out), out


def decreasing(values, slack=1.0):
    v = np.asarray(values, float)
    return bool(np.all(v[1:] < slack * v[:-1]))


def test_every_study_ran_and_wrote_its_tables(suite):
    results, out = suite
    assert list(results) == ["solver", "timestep", "pipeline", "thesis", "libigl", "transfer", "speed", "lattice"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["quick"] is True and set(summary["studies"]) == set(results)
    for name, res in results.items():
        if name == "libigl" and not HAVE_IGL:
            assert res.skipped and "libigl" in res.skipped
            continue
        assert res.skipped is None, (name, res.skipped)
        csvs = [p for p in res.files if p.suffix == ".csv"]
        assert csvs, name
        for p in csvs:
            lines = p.read_text().splitlines()
            assert len(lines) >= 2, p  # a header and at least one row


@pytest.mark.skipif(not HAVE_MPL, reason="matplotlib not installed (the bench extra): no plots to check")
def test_plots_are_written(suite):
    results, _ = suite
    for name, res in results.items():
        if res.skipped:
            continue
        pngs = [p for p in res.files if p.suffix == ".png"]
        assert len(pngs) == 1, (name, res.files)
        assert pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_solver_errors_fall_at_their_orders(suite):
    key = suite[0]["solver"].key
    o = key["orders"]
    assert 1.8 < o["square"] < 2.2, o
    assert 1.6 < o["disc curved"] < 2.3, o
    assert 0.5 < o["disc staircase"] < 2.2, o  # the staircase is first order, unevenly
    assert 0.8 < o["dynamic euler"] < 1.5, o
    assert 1.7 < o["dynamic newmark"] < 2.3, o
    for problem in ("square", "disc curved", "dynamic euler", "dynamic newmark"):
        assert decreasing(key["errors"][problem]), (problem, key["errors"][problem])
    # the curved edge is more accurate than the staircase on the finest grid
    assert key["errors"]["disc curved"][-1] < key["errors"]["disc staircase"][-1]
    assert key["dense_sparse_error_gap"] < 1e-6
    assert abs(key["square_centre"] / 0.00126532 - 1) < 0.01
    assert key["step"]["speedup"] > 1


def test_time_step_errors_fall_at_their_orders(suite):
    key = suite[0]["timestep"].key
    o = key["orders"]
    assert 0.7 < o["release euler"] < 1.3, o
    assert 1.7 < o["release newmark"] < 2.3, o
    for case in ("release euler", "step euler", "step newmark"):
        assert decreasing(key["errors"][case]), (case, key["errors"][case])
    errs = key["errors"]["release newmark"]
    assert errs[-1] < 1e-2 * errs[0]
    # newmark beats euler at the Scene's default dt
    d = key["at_default_dt"]
    assert d["release newmark"] < d["release euler"] and d["step newmark"] < d["step euler"]


def test_pipeline_rows_are_complete(suite):
    res = suite[0]["pipeline"]
    rows = res.tables["mesh_size"] + res.tables["resolution"]
    assert rows
    for r in rows:
        assert r["region_vertices"] > 0 and r["active_nodes"] > 0, r
        for k in ("first_ms", "steady_ms", "moving_ms"):
            assert math.isfinite(r[k]) and r[k] > 0, (k, r)
    # on a fixed cap of the sphere, the region's vertex count follows the mesh density
    reg = res.key["sphere_region_vertices"]
    assert reg[1] > 2 * reg[0]


def test_thesis_approach_agrees_with_the_scene(suite):
    res = suite[0]["thesis"]
    assert res.key["difference"] < 1e-9
    assert all(r["ratio"] > 1 for r in res.tables["thesis"])


@pytest.mark.skipif(not HAVE_IGL, reason="libigl not installed (the bench extra): study 5 does not run")
def test_libigl_comparison_is_sane(suite):
    res = suite[0]["libigl"]
    sheet = res.tables["sheet"]
    densities = sorted({r["sheet_vertices"] for r in sheet})
    igl_errors = [next(r["error"] for r in sheet if r["method"] == "libigl" and r["sheet_vertices"] == d)
                  for d in densities]
    assert decreasing(igl_errors), igl_errors
    for d in densities:
        pg_errors = [r["error"] for r in sheet if r["method"] == "proxygrid" and r["sheet_vertices"] == d]
        assert decreasing(pg_errors) and pg_errors[-1] < 0.05, pg_errors
    assert max(res.key["bunny_back_difference"]) < 0.15, res.key
    assert all(0.85 < p < 1.15 for p in res.key["bunny_back_peak_ratio"]), res.key
    # judged by the error against the grid-free reference (issue 28, item 5): on the back proxygrid
    # is within DESIGN.md's 3 % of it and closer than libigl; every figure is there
    back = res.key["bunny_errors"]["back"]
    assert max(back["proxygrid_field_error"]) < 0.03 and max(map(abs, back["proxygrid_peak_error"])) < 0.03, back
    assert all(p < g for p, g in zip(back["proxygrid_field_error"], back["libigl_field_error"], strict=True)), back
    for errors in res.key["bunny_errors"].values():
        assert all(math.isfinite(e) and abs(e) < 1.0 for v in errors.values() for e in v), errors
    assert "grid-free reference" in res.key["bunny_verdict"]


def test_transfer_is_second_order_and_resolution_independent(suite):
    key = suite[0]["transfer"].key
    for case, p in key["transfer_orders"].items():
        assert 1.7 < p < 2.3, (case, p)
        assert decreasing(key["transfer_errors"][case]), case
    if "independence_peak" in key:
        assert key["independence_peak"] < 0.03 and key["independence_field"] < 0.05, key


def test_speed_figures_run_and_are_sane(suite):
    """Study 7 (issue 16): the same region at two densities gives the same dent; forces in time stay
    finite and move; the figures are there (their speed is not checked)."""
    res = suite[0]["speed"]
    key = res.key
    assert key["density_finite"] and key["in_time_finite"], key
    assert key["density_peak_spread"] < 0.05, key
    # against the grid-free reference (at the bunny's own vertices): the same error at each density
    errors = key["density_field_error"]
    assert all(math.isfinite(e) and 0 <= e < 1.0 for e in errors) and max(errors) - min(errors) < 0.02, key
    assert all(math.isfinite(e) for e in key["density_peak_error"]), key
    assert all(p > 0 for p in key["in_time_peaks"]), key
    assert key["held_fps"] > 0 and key["moving_fps"] > 0 and key["moving_growth"] > 0, key
    assert [r["subdivisions"] for r in res.tables["density"]] == [0, 1]
    assert len(res.tables["targets"]) == 4 and all(isinstance(r["met"], bool) for r in res.tables["targets"])


def test_lattice_figures_run_and_are_sane(suite):
    """Study 7b (issue 16): on a dense cap both maps' dents are within 0.3 % of the exact clamped cap's
    (issue 28, item 5: judged against the reference; measured 1.57e-3 and 1.45e-3 / 1.66e-3 of the peak,
    field, lattice / full, on the two quick sheets), the lattice map's error within 10 % of the full
    LSCM's, and the two dents within 1 % of each other (their speed is not checked)."""
    rows = suite[0]["lattice"].tables["lattice"]
    assert [r["vertices"] for r in rows] == [121**2, 181**2]
    for r in rows:
        for m in ("lattice", "full"):
            assert abs(r[f"{m}_peak_error"]) < 0.003 and r[f"{m}_field_error"] < 0.003, r
        assert r["lattice_field_error"] <= 1.1 * r["full_field_error"], r
    assert "as accurate as" in suite[0]["lattice"].key["verdict"]
    assert all(r["difference"] < 0.01 and r["region_vertices"] > 0 for r in rows), rows
    assert all(r["lattice_ms"] > 0 and r["full_ms"] > 0 for r in rows), rows


def test_command_line_rejects_an_unknown_study(tmp_path):
    with pytest.raises(SystemExit):
        main(["--quick", "--out", str(tmp_path), "--only", "nosuch"])
