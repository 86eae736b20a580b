"""The dent belongs to the surface, not to the map (issue 14): the grid operator carries the surface's
metric, so the plate on the grid is the clamped surface plate D (Laplace-Beltrami)^2 w = q.

References: the spherical cap's axisymmetric ODE in closed form (tests/_plate_reference.py) and the
cylinder's (developable: the surface plate is the flat plate on the unrolled region, by a Ritz solve
checked against libigl's converging cotan bilaplacian); the harness is benchmarks.study_cap.
"""

import numpy as np
import pytest

import proxygrid as pg
from benchmarks.study_cap import MATERIAL, Sphere, cap_row, cylinder_rows

PROJECTIONS = ("conformal", "boundary-first")


@pytest.fixture(scope="module")
def sphere():
    return Sphere(6)  # the unit icosphere, 41k vertices


@pytest.mark.parametrize("alpha", [30, 60, 90])
@pytest.mark.parametrize("projection", PROJECTIONS)
def test_the_spherical_cap_dents_like_the_surface_plate(sphere, alpha, projection):
    row = cap_row(sphere, alpha, projection, 65)
    print(f"cap {alpha} deg, {projection}, 65 nodes: peak {row['peak']:.4f}, field {row['field']:.4f}")
    assert abs(row["peak"] - 1) < 0.02 and row["field"] < 0.03


@pytest.mark.parametrize("projection", PROJECTIONS)
def test_second_order_in_the_grid_on_a_30_degree_cap(sphere, projection):
    # The whole cap loaded: the load's own edge (whole nodes, DESIGN.md step 5) is a staircase whose
    # error is first order and uneven, which would hide the operator's order.
    resolutions = (17, 33, 65)
    errors = np.array([abs(cap_row(sphere, 30, projection, n, load=1.0)["peak"] - 1) for n in resolutions])
    h = 1.0 / (np.array(resolutions) - 3.0)  # the grid's spacing: the region's width over resolution - 3
    orders = np.log(errors[:-1] / errors[1:]) / np.log(h[:-1] / h[1:])
    fitted = float(np.polyfit(np.log(h), np.log(errors), 1)[0])
    print(f"30 deg cap, {projection}: errors {np.round(errors, 5)}, orders {np.round(orders, 2)}, fitted {fitted:.2f}")
    assert 1.8 <= fitted <= 2.2


def test_conformal_and_boundary_first_give_the_same_dent_on_the_bunny():
    from benchmarks._common import have_bunny
    from benchmarks.study_cap import bunny_rows

    if not have_bunny():
        pytest.fail("../shared/meshes/stanford-bunny.obj is missing")
    rows = bunny_rows(resolution=65)
    worst = max(r["difference"] for r in rows)
    print("bunny, conformal against boundary-first at 10 positions: worst difference / peak", round(worst, 4))
    assert len(rows) == 10 and worst < 0.03


def test_the_cylinder_dents_like_its_unrolled_plate():
    rows, ref = cylinder_rows((65,), ("conformal",))
    (row,) = [r for r in rows if r["method"] == "conformal"]
    print(f"cylinder: peak {row['peak']:.4f} of {ref.peak:.6g}, field {row['field']:.4f}")
    assert abs(row["peak"] - 1) < 0.03 and row["field"] < 0.03


def test_a_flat_piece_has_no_metric_and_a_curved_one_has():
    from _sheets import sheet

    v, f = sheet(21, 1.0)
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 0.2, 0.6)
    for projection in ("conformal", "planar", "boundary-first"):
        report = pg.DeformReport()
        pg.deform((v, f), [force], resolution=17, projection=projection, report=report)
        assert report.grids[0].metric is None  # the flat stencil, bit for bit
    curved = v.copy()
    curved[:, 2] = 0.3 * (curved[:, 0] ** 2 + curved[:, 1] ** 2)  # doubly curved: no map is an isometry
    for projection, shear in (("conformal", False), ("boundary-first", False), ("planar", True)):
        report = pg.DeformReport()
        pg.deform((curved, f), [force], pg.Material(**MATERIAL), resolution=17, projection=projection, report=report)
        metric = report.grids[0].metric
        assert report.grids[0].method == projection and metric is not None
        assert (metric.a_uv is not None) == shear  # conformal maps keep the 13-point stencil


def test_the_planar_map_converges_to_the_same_dent(sphere):
    # The planar projection shears a cap (g_12 != 0): the metric's cross term makes it the surface's
    # plate too; its clamping at the curved rim is second order (docs/solver.md, the knight rays): on the
    # 60 deg cap 1.27 % / 0.40 % off at 65 / 129 nodes, ratio 3.2 (4.90 / 2.74 %, ratio 1.79, while its
    # clamping read the cross term's farther reaches by the plain rule).
    near = cap_row(sphere, 30, "planar", 65)
    coarse, fine = (cap_row(sphere, 60, "planar", n) for n in (65, 129))
    print(f"planar: 30 deg cap peak {near['peak']:.4f}; 60 deg cap peak error {abs(coarse['peak'] - 1):.4f} at 65 "
          f"nodes, {abs(fine['peak'] - 1):.4f} at 129")
    assert abs(near["peak"] - 1) < 0.015 and near["field"] < 0.015
    assert 2.6 < abs(coarse["peak"] - 1) / abs(fine["peak"] - 1) < 4.5 and abs(fine["peak"] - 1) < 0.006


def test_the_curved_dent_does_not_depend_on_the_mesh_units():
    import math
    import warnings

    import trimesh

    s = trimesh.creation.icosphere(subdivisions=4)
    v0, f = np.asarray(s.vertices), np.asarray(s.faces)
    pole = int(np.argmax(v0[:, 2]))
    a = math.radians(60)
    dents = []
    for scale in (1e-3, 1.0, 1e3):
        v = v0 * scale
        # pressure scaled so that the dent (q R^4 / D) scales like the mesh: a physical dent at every size
        force = pg.Force(v[pole], -v0[pole], scale**-3, scale * 2 * math.sin(a / 4), scale * 2 * math.sin(a / 2))
        report = pg.DeformReport()
        with warnings.catch_warnings():
            warnings.simplefilter("error", pg.ProxygridWarning)
            d = pg.deform((v, f), [force], resolution=33, report=report) - v
        assert report.grids[0].metric is not None
        dents.append(-(d[pole] @ v0[pole]) / scale)
    print("60 deg cap dent / scale at 1e-3, 1, 1e3:", dents)
    assert max(dents) - min(dents) <= 1e-4 * max(dents)
