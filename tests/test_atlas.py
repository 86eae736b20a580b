"""The atlas of overlapping charts (issue 29): where one flat map cannot hold a piece.

Judged against the grid-free reference of the surface plate (`benchmarks.truth`), never against
another of our own answers. The surfaces are generated (`benchmarks.atlas_meshes`). A capped tube whose
whole circumference lies inside the sphere folds under every map (or falls back to the mean-value
embedding): its dent was 7 to 91 % off on one map, and is within a few tenths of a percent on charts.
"""

from types import SimpleNamespace

import numpy as np
import pytest

import proxygrid as pg
import transfer
from benchmarks.atlas_meshes import finger, tube
from benchmarks import truth as T
from benchmarks._common import along, welded_displacement
from benchmarks.asset_checks import Poke, checks
from proxygrid.pipeline import atlas as atlas_mod
from proxygrid.pipeline import run as pipeline
from proxygrid.stats import DeformReport
from solver import Metric

A = 0.25  # the tube's radius
CENTER = np.array([A, 0.0, 0.0])
PUSH = np.array([-1.0, 0.0, 0.0])


def _deform(mesh, center, direction, R, resolution, projection="conformal"):
    report = DeformReport()
    out = pg.deform(mesh, [pg.Force(center, direction, 1.0, R / 3, R)], resolution=resolution,
                    projection=projection, report=report)
    return along(welded_displacement(mesh, out), direction), out, report


@pytest.fixture(scope="module")
def tube_case():
    v, f = tube(A, 4.0, 40)
    R = 2 * A
    ref = T.truth((v, f), CENTER, PUSH, 1.0, R / 3, R, levels=(0, 1, 2))
    return pg.Mesh(v, f), ref, R


def _errors(w, ref):
    e = w[ref.vertices] - ref.extrapolated
    return w[ref.vertices].max() / ref.peak - 1, float(np.abs(e).max() / ref.peak)


def test_cubic_weights_reproduce_cubics():
    rng = np.random.default_rng(0)
    grid = transfer.Grid(origin=np.array([-0.3, 0.2]), h=0.1, shape=(12, 9))
    uv = np.column_stack([rng.uniform(-0.1, 0.5, 50), rng.uniform(0.4, 0.8, 50)])
    nodes, w = atlas_mod.bicubic(grid, uv)
    assert (nodes >= 0).all()
    nu = grid.node_uv().reshape(-1, 2)

    def cubic(p):
        u, v = p[:, 0], p[:, 1]
        return 1 + 2 * u - 3 * v + u * v**2 - 4 * u**3 + 0.5 * v**3 + u**3 * v**3

    np.testing.assert_allclose((w * cubic(nu)[nodes]).sum(axis=1), cubic(uv), rtol=0, atol=1e-12)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-13)


def test_one_chart_serves_unless_the_map_falls_back_folds_or_its_scale_spreads(monkeypatch):
    active = np.zeros((5, 5), dtype=bool)
    active[1:-1, 1:-1] = True
    flat = SimpleNamespace(method="conformal", metric=None, active=active)
    assert atlas_mod.one_chart_reason(flat, "conformal") is None
    fell = SimpleNamespace(method="mean-value", metric=None, active=active)
    assert "mean-value" in atlas_mod.one_chart_reason(fell, "conformal")
    assert "every map folds" in atlas_mod.one_chart_reason(None, "conformal", ValueError("x"))
    ones = np.ones((5, 5))
    spread = ones.copy()
    spread[2, 2] = 1 / 5.0  # sqrt(det g) = 5 at one node, 1 elsewhere: 5 > 4
    metric = Metric(inv_area=spread, a_u=np.ones((4, 5)), a_v=np.ones((5, 4)))
    wide = SimpleNamespace(method="conformal", metric=metric, active=active)
    assert atlas_mod.SCALE_BOUND is None  # the default: the scale alone never asks for charts
    assert atlas_mod.one_chart_reason(wide, "conformal") is None
    monkeypatch.setattr(atlas_mod, "SCALE_BOUND", 4.0)
    assert "5 times" in atlas_mod.one_chart_reason(wide, "conformal")
    metric = Metric(inv_area=np.full((5, 5), 1 / 3.0), a_u=np.ones((4, 5)), a_v=np.ones((5, 4)))
    assert atlas_mod.one_chart_reason(SimpleNamespace(method="conformal", metric=metric, active=active),
                                      "conformal") is None


def test_a_tube_clamped_at_both_ends_is_charted_and_converges(tube_case):
    mesh, ref, R = tube_case
    errs = {}
    for res in (33, 65, 129):
        w, _, report = _deform(mesh, CENTER, PUSH, R, res)
        errs[res] = _errors(w, ref)
        assert len(report.atlases) == 1 and "charts" in report.atlases[0], report.atlases
        assert not report.warnings, report.warnings
    assert abs(errs[65][0]) < 0.02 and errs[65][1] < 0.03, errs
    assert abs(errs[33][0]) < 0.08, errs
    assert errs[129][1] <= errs[65][1] + ref.relative_uncertainty, errs


def test_a_tube_on_one_map_was_wrong(tube_case, monkeypatch):
    """The control: the same tube with the atlas refused is solved on the mean-value embedding,
    said in a warning, and its dent is far off (so the test above measures the atlas)."""
    mesh, ref, R = tube_case
    monkeypatch.setattr(pipeline, "build_atlas", lambda *a, **k: "refused here")
    with pytest.warns(pg.ProxygridWarning, match="one map cannot hold the piece"):
        w, _, report = _deform(mesh, CENTER, PUSH, R, 33)
    assert _errors(w, ref)[1] > 0.05
    assert report.atlases == []


def test_every_projection_gives_the_same_dent_on_the_tube(tube_case):
    mesh, ref, R = tube_case
    peaks = {p: _errors(_deform(mesh, CENTER, PUSH, R, 65, p)[0], ref)[0] for p in
             ("conformal", "planar", "boundary-first")}
    assert max(peaks.values()) - min(peaks.values()) < 0.02, peaks
    assert max(abs(x) for x in peaks.values()) < 0.02, peaks


def test_no_seam_between_charts_and_nothing_moves_outside(tube_case):
    mesh, ref, R = tube_case
    v, f = mesh.welded_vertices, mesh.welded_faces
    _, out, report = _deform(mesh, CENTER, PUSH, R, 65)
    d = welded_displacement(mesh, out)
    scale = 0.2 * R / np.linalg.norm(d, axis=1).max()
    c = checks(v, f, Poke(CENTER, PUSH, R), d * scale)
    assert c.crack < 1 and c.flips == 0 and c.outside == 0.0, c
    # the strain across edges whose ends two different charts move stays below the largest strain
    owner = np.full(len(v), -1)
    for k, g in enumerate(report.grids):
        owner[g.moved] = k
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    strain = np.linalg.norm(d[e[:, 0]] - d[e[:, 1]], axis=1) / np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    seam = (owner[e[:, 0]] >= 0) & (owner[e[:, 1]] >= 0) & (owner[e[:, 0]] != owner[e[:, 1]])
    assert seam.any()
    assert strain[seam].max() < strain.max(), (strain[seam].max(), strain.max())


def test_forced_charts_on_a_flat_sheet_match_one_grid(monkeypatch):
    """Coupling alone: on a flat sheet every chart is exact, so many small charts must give the one
    grid's dent, to the interpolation's error (measured 0.24 % of the peak at 65 nodes, where the one
    grid is 0.17 % from the exact clamped disc)."""
    v, f = T.flat_sheet(3000, 1.3, seed=1)
    mesh = pg.Mesh(v, f)
    c, dn, R = np.zeros(3), np.array([0.0, 0.0, -1.0]), 1.0
    one, _, _ = _deform(mesh, c, dn, R, 65)
    monkeypatch.setattr(pipeline, "one_chart_reason", lambda *a, **k: "forced by the test")
    real = atlas_mod.cover
    monkeypatch.setattr(atlas_mod, "cover", lambda p, fc, s, spacing, *rest: real(p, fc, s, spacing / 3, *rest))
    many, _, report = _deform(mesh, c, dn, R, 65)
    charts = int(report.atlases[0].split(": ")[-1].split(" charts")[0])
    assert charts >= 10, report.atlases
    assert np.abs(many - one).max() < 5e-3 * np.abs(one).max()


def test_a_piece_no_atlas_covers_is_said_not_silent():
    """The root of a finger standing on a plane: the region is an annulus round the finger, every
    map falls back to the mean-value embedding, and (today) no atlas fits the chart limits there
    (the charts that straddle the plane and the finger stretch too much): one warning names the piece,
    why one map cannot hold it and why no atlas was made, and the dent is still made."""
    v, f = finger()
    mesh = pg.Mesh(v, f)
    c, dn, R = np.array([A, 0.0, 0.15]), np.array([-1.0, 0.0, 0.0]), 2 * A
    with pytest.warns(pg.ProxygridWarning, match=r"one map cannot hold the piece of \d+ vertices .*no atlas"):
        w, _, report = _deform(mesh, c, dn, R, 65)
    assert report.atlases == [] and len(report.warnings) == 1
    assert np.abs(w).max() > 0


@pytest.mark.slow
def test_a_tube_four_times_its_radius_converges():
    v, f = tube(A, 4.0, 40)
    mesh, R = pg.Mesh(v, f), 4 * A
    ref = T.truth((v, f), CENTER, PUSH, 1.0, R / 3, R, levels=(0, 1, 2))
    errs = [_errors(_deform(mesh, CENTER, PUSH, R, res)[0], ref) for res in (33, 65, 129)]
    assert abs(errs[1][0]) < 0.02 and errs[1][1] < 0.03, errs
    assert errs[2][1] <= errs[1][1] + ref.relative_uncertainty, errs


def test_the_atlas_study_runs_quick(capsys):
    from benchmarks import study_atlas

    rows = study_atlas.study(quick=True)
    assert [r["nodes"] for r in rows] == [33, 65]
    assert all(r["atlas"]["charts"] > 1 and r["one"]["charts"] == 0 for r in rows)
    assert abs(rows[1]["atlas"]["peak"]) < 0.02 < abs(rows[0]["one"]["peak"])
    assert study_atlas.main(["--quick"]) == 0
    assert "| 2 a | 65 |" in capsys.readouterr().out
