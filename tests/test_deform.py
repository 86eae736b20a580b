"""The proxy-grid pipeline on flat sheets: thesis parity, flat regions, convergence, bad input."""

import numpy as np
import pytest

from proxygrid import Force, Material, MeshError, ProxygridError, ProxygridWarning, deform
from proxygrid.deform import DeformReport

from benchmarks._common import lattice, random_sheet


def direct_lattice_solve(V, spacing, center, radius, force_radius, magnitude, direction, material):
    """DESIGN.md's 13-point stencil written out node by node on the lattice vertices of the box."""
    b, c, d = material.b, material.c, material.d
    su0, su1, sv0, sv1 = material.su0, material.su1, material.sv0, material.sv1
    k = int(round(radius / spacing))  # the box's border, the fixed ring, is k steps out
    ids = {}
    for i in range(-k + 1, k):
        for j in range(-k + 1, k):
            ids[(i, j)] = len(ids)
    n = len(ids)
    A = np.zeros((n, n))
    rhs = np.zeros((n, 3))
    normal = np.array([0.0, 0.0, 1.0])
    h4 = spacing**4
    for (i, j), p in ids.items():
        pos = np.array([center[0] + i * spacing, center[1] + j * spacing, 0.0])
        if np.linalg.norm(pos - center) <= force_radius:
            rhs[p] += magnitude * direction

        def add(ii, jj, w, p=p):
            if (ii, jj) in ids:
                A[p, ids[(ii, jj)]] += w

        for axis, coef, (s_minus, s_plus) in ((0, b, (su0, su1)), (1, d, (sv0, sv1))):
            for step, s in ((-1, s_minus), (+1, s_plus)):
                one = (i + step, j) if axis == 0 else (i, j + step)
                two = (i + 2 * step, j) if axis == 0 else (i, j + 2 * step)
                add(*one, -4 * coef / h4)
                if one in ids:
                    add(*two, coef / h4)
                else:  # ghost mirrored through the fixed neighbour
                    A[p, p] += coef / h4
                    rhs[p] += 2 * coef * s * normal / spacing**3
            A[p, p] += 6 * coef / h4
        for di, wi in ((-1, 1), (0, -2), (1, 1)):
            for dj, wj in ((-1, 1), (0, -2), (1, 1)):
                add(i + di, j + dj, c * wi * wj / h4)
    q = np.linalg.solve(A, rhs)
    return ids, q


def test_thesis_parity_box_on_a_regular_lattice():
    spacing = 0.1
    V, F = lattice(spacing, 2.0)
    center = np.array([0.3, -0.2, 0.0])  # a lattice vertex, off the sheet's center
    mat = Material(b=1.0, c=1.5, d=2.0, su0=0.05, su1=-0.02, sv0=0.0, sv1=0.03)
    force = Force(center, [0.0, 0.3, -1.0], 2.0, 0.35, 1.0)
    report = DeformReport()
    out = deform((V, F), [force], mat, spacing=spacing, projection="planar", region="box",
                 u_axis=[1, 0, 0], report=report)
    grid = report.grids[0]
    assert grid.grid.h == spacing and grid.grid.shape == (21, 21)
    # the grid nodes coincide with lattice vertices
    nodes = grid.node_rest[grid.active]
    assert np.isfinite(nodes).all()
    assert np.allclose(nodes[:, :2] / spacing, np.round(nodes[:, :2] / spacing), atol=1e-9, rtol=0)
    direction = np.array([0.0, 0.3, -1.0]) / np.linalg.norm([0.0, 0.3, -1.0])
    ids, q = direct_lattice_solve(V, spacing, center, 1.0, 0.35, 2.0, direction, mat)
    expected = np.zeros_like(V)
    key = np.round((V[:, :2] - center[:2]) / spacing).astype(int)
    for row, (i, j) in enumerate(key):
        if (i, j) in ids:
            expected[row] = q[ids[(i, j)]]
    got = out - V
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()


def test_flat_sheet_conformal_equals_planar_and_moves_the_disc():
    V, F = random_sheet(4000, 2.0, seed=1)
    force = Force([0.1, 0.05, 0.0], [0, 0, -1], 1.0, 0.3, 0.97)
    out_c = deform((V, F), [force], projection="conformal")
    out_p = deform((V, F), [force], projection="planar")
    peak = np.abs(out_p - V).max()
    assert np.abs(out_c - out_p).max() <= 1e-9 * peak
    moved = np.linalg.norm(out_p - V, axis=1) > 0
    r = np.linalg.norm(V[:, :2] - [0.1, 0.05], axis=1)
    assert np.all(r[moved] < 0.97)
    assert np.all(moved[r < 0.9])  # every vertex well inside the disc moves


def test_flat_sphere_region_peak_approaches_the_clamped_circular_plate():
    """Uniform load over the whole disc: w(0) = p a^4 / (64 D)."""
    V, F = lattice(0.02, 1.5)
    a, p = 1.0, 1.0
    exact = p * a**4 / 64
    errors = []
    for res in (17, 33, 65):
        force = Force([0, 0, 0], [0, 0, 1], p, 2 * a, a)
        with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: its force radius 2 exceeds its deformation radius 1"):
            out = deform((V, F), [force], Material(), resolution=res, projection="planar")
        errors.append(abs(out[:, 2].max() / exact - 1))
    print("flat disc, peak relative error by resolution 17, 33, 65:", errors)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.06


def test_locality_on_flat_sheet():
    V, F = random_sheet(3000, 2.0, seed=2)
    rng = np.random.default_rng(3)
    for _ in range(5):
        c = np.r_[rng.uniform(-1, 1, 2), 0.0]
        R = rng.uniform(0.3, 0.9)
        out = deform((V, F), [Force(c, rng.normal(size=3), 1.0, R / 2, R)])
        moved = np.linalg.norm(out - V, axis=1) > 0
        assert np.all(np.linalg.norm(V[moved] - c, axis=1) < R)


def test_resolution_independence_on_flat_lattices():
    force = Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 0.3, 1.0)
    Va, Fa = lattice(0.1, 1.5)
    Vb, Fb = lattice(0.025, 1.5)
    da = deform((Va, Fa), [force], projection="planar", u_axis=[1, 0, 0]) - Va
    db = deform((Vb, Fb), [force], projection="planar", u_axis=[1, 0, 0]) - Vb
    # common points: every coarse vertex is a fine vertex
    key_b = {tuple(k): i for i, k in enumerate(np.round(Vb[:, :2] / 0.025).astype(int))}
    rows = [key_b[tuple(k)] for k in np.round(Va[:, :2] / 0.025).astype(int)]
    peak = np.abs(db).max()
    assert np.abs(da - db[rows]).max() <= 1e-6 * peak


def test_box_region_converges_at_second_order_on_an_irregular_sheet():
    """A uniform load over the whole box (a load whose edge cut through the grid would be a
    staircase, first order by itself), against the same problem on a fine lattice."""
    V, F = random_sheet(6000, 1.6, seed=4)
    force = Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 2.0, 1.0)
    fine_V, fine_F = lattice(1 / 128, 1.2)
    with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: its force radius 2 exceeds its deformation radius 1"):
        ref = deform((fine_V, fine_F), [force], resolution=257, projection="planar", region="box",
                     u_axis=[1, 0, 0]) - fine_V
    # the reference on the fine lattice, sampled at the irregular vertices by bilinear lookup
    from scipy.interpolate import RegularGridInterpolator
    k = int(round(1.2 * 128))
    x = np.arange(-k, k + 1) / 128
    interp = RegularGridInterpolator((x, x), ref[:, 2].reshape(x.size, x.size))
    inside = np.abs(V[:, :2]).max(axis=1) < 1.0
    want = interp(V[inside, :2])
    errors = []
    for res in (17, 33, 65):
        with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: its force radius 2 exceeds its deformation radius 1"):
            got = deform((V, F), [force], resolution=res, projection="planar", region="box",
                         u_axis=[1, 0, 0]) - V
        errors.append(np.abs(got[inside, 2] - want).max() / np.abs(want).max())
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    print("box on an irregular sheet: errors", errors, "orders", orders)
    assert np.all(orders > 1.7)


def test_force_that_catches_no_vertex_leaves_the_mesh_unchanged():
    V, F = lattice(0.1, 1.0)
    with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: its deformation region .* catches no vertex"):
        out = deform((V, F), [Force([10, 10, 10], [0, 0, 1], 1.0, 0.5, 1.0)])
    assert np.array_equal(out, V)


def test_direction_with_zero_components_is_ordinary_and_zero_direction_is_an_error():
    V, F = lattice(0.1, 1.0)
    out = deform((V, F), [Force([0, 0, 0], [0, 0, 2.0], 1.0, 0.5, 0.8)])
    assert out[:, 2].max() > 0 and np.abs(out[:, :2] - V[:, :2]).max() < 1e-12
    with pytest.raises(ProxygridError, match="direction"):
        Force([0, 0, 0], [0, 0, 0], 1.0, 0.5, 0.8)


@pytest.mark.parametrize(
    "kwargs,words",
    [
        (dict(resolution=3), "resolution=3"),
        (dict(spacing=-1.0), "spacing=-1.0"),
        (dict(projection="cylindrical"), "projection='cylindrical'"),
        (dict(region="cube"), "region='cube'"),
        (dict(u_axis=[0, 0, 0]), "u_axis"),
    ],
)
def test_bad_options(kwargs, words):
    V, F = lattice(0.1, 1.0)
    with pytest.raises(ProxygridError) as err:
        deform((V, F), [Force([0, 0, 0], [0, 0, 1], 1.0, 0.5, 0.8)], **kwargs)
    assert words in str(err.value)


def test_bad_mesh_files(tmp_path):
    force = Force([0, 0, 0], [0, 0, 1], 1.0, 0.5, 0.8)
    missing = tmp_path / "missing.obj"
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    text = tmp_path / "notes.obj"
    text.write_text("this is not a mesh\nat all\n")
    nofaces = tmp_path / "points.obj"
    nofaces.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    for path in (missing, empty, text, nofaces, nan):
        with pytest.raises(MeshError) as err:
            deform(path, [force])
        assert path.name in str(err.value)
        assert "\n" not in str(err.value)


def test_a_force_that_is_not_a_force_is_named():
    import proxygrid as pg
    from _sheets import sheet

    good = pg.Force([0, 0, 0], [0, 0, -1], 1.0, 0.1, 0.3)
    with pytest.raises(pg.ProxygridError, match=r"^forces\[1\]: expected a proxygrid.Force, got dict$"):
        pg.deform(sheet(), [good, {"center": [0, 0, 0]}])
    with pytest.raises(pg.SceneError, match=r"^forces\[0\]: expected a proxygrid.Force, got int$"):
        pg.Scene(sheet(), forces=[3])
