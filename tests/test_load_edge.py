"""The load's edge (issue 28): each node carries the part of its cell inside the force's ball.

Counting the nodes within the force radius whole puts on the grid a load whose total is off by O(h), with
a sign that changes from one resolution to the next: on the shared bunny that alone was the erratic error
at the head top (the load's area +13.7 % at 65 nodes, the peak +19.5 %; -7.6 % at 49, the peak -4.5 %)
and most of the error on its back (+0.88 % of load, +0.93 % of peak at 65). The part of each cell inside
(`proxygrid.forces.point.coverage`) makes the total right to O(h^2). The thesis's box keeps whole nodes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import proxygrid as pg
from benchmarks import truth as tr
from proxygrid.forces.point import coverage, within


def test_coverage_is_exact_for_an_edge_along_a_grid_line():
    h, r = 0.1, 0.537
    x = np.arange(12) * h
    d = np.tile(x[:, None], (1, 5))  # the distance grows along u only
    expected = np.clip(0.5 + (r - x) / h, 0.0, 1.0)
    np.testing.assert_allclose(coverage(d, r)[:, 2], expected, atol=1e-15)
    assert coverage(d, r)[5, 2] == pytest.approx(0.87)  # the cell [0.45, 0.55]: 0.537 - 0.45 = 0.087 inside


def test_coverage_is_zero_off_the_surface_and_whole_where_no_neighbour_is_on_it():
    d = np.full((4, 4), np.nan)
    d[1, 1] = 0.05
    d[2, 2] = 0.5
    c = coverage(d, 0.1)
    assert c[1, 1] == 1.0 and c[2, 2] == 0.0
    assert np.count_nonzero(c) == 1


@pytest.fixture(scope="module")
def sheet():
    return pg.load_mesh(tr.flat_sheet(4000, 1.3, 0), name="sheet")


def _deform(mesh, force_radius, resolution, region="sphere"):
    report = pg.DeformReport()
    force = pg.Force([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 1.0, force_radius, 1.0)
    moved = pg.deform(mesh, [force], resolution=resolution, region=region, report=report)
    return moved, report.grids[0]


@pytest.mark.parametrize("force_radius", [0.3, 0.5])
def test_the_load_on_a_flat_disc_has_the_balls_area(sheet, force_radius):
    """The load's area, sum of the nodes' parts times h^2, against pi r^2 at 25 to 97 nodes: within 1.4 %
    at 25 nodes and 0.5 % from 33 on (measured +1.33 % at 25, -0.15 to +0.47 % after; whole nodes: -3.1 to
    +8.5 %)."""
    errors, whole = [], []
    for resolution in (25, 33, 41, 49, 57, 65, 97):
        _, g = _deform(sheet, force_radius, resolution)
        d = np.linalg.norm(g.node_rest - 0.0, axis=2)
        area = math.pi * force_radius**2
        errors.append(np.where(g.active, coverage(d, force_radius), 0.0).sum() * g.h**2 / area - 1)
        whole.append((g.active & within(d, force_radius)).sum() * g.h**2 / area - 1)
    errors = np.abs(errors)
    assert errors[0] < 0.014 and errors[1:].max() < 0.005, errors
    assert np.abs(whole).max() > 0.015  # what counting whole nodes did


def test_the_patch_loaded_clamped_disc_converges_monotonically(sheet):
    """The clamped disc of radius 1 loaded on r < 1/2 (Timoshenko and Woinowsky-Krieger section 18), peak
    against the exact one: +0.45 / +0.26 / +0.19 / +0.14 / +0.10 % at 33 / 41 / 49 / 57 / 65 nodes (whole
    nodes: the load's area alone +0.16 / +3.34 / +1.33 / +0.78 / -0.76 %)."""
    exact = float(tr.clamped_disc(1.0, 0.5, 0.0))
    errors = []
    for resolution in (33, 41, 49, 57, 65):
        moved, _ = _deform(sheet, 0.5, resolution)
        errors.append(np.abs(moved - sheet.vertices)[:, 2].max() / exact - 1)
    errors = np.array(errors)
    assert np.all(errors > 0) and errors[0] < 0.006 and errors[-1] < 0.0015, errors
    assert np.all(np.diff(errors) < 0), errors


def test_the_box_keeps_whole_nodes(sheet):
    """region="box" is the thesis's own rule (DESIGN.md step 5): a node within the force radius carries the
    whole pressure, one outside none."""
    _, g = _deform(sheet, 0.3, 33, region="box")
    assert g.load_edge == "node"
    state = pg.Force([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 2.5, 0.3, 1.0).at(1.0)
    load = g.load([state])[..., 2]
    d = np.linalg.norm(g.node_rest, axis=2)
    assert set(np.unique(load)) == {0.0, -2.5}
    assert np.array_equal(load != 0, g.active & within(d, 0.3))
    _, s = _deform(sheet, 0.3, 33)
    assert s.load_edge == "cell"
    partial = s.load([state])[..., 2]
    assert np.count_nonzero((partial != 0) & (partial != -2.5)) > 20  # the nodes along the ball's edge
