"""The grid-free reference of benchmarks/truth.py (issue 28, item 1) is right where the answer is
known, says how right it is, does not depend on the mesh, and converges on the bunny, where proxygrid
is then judged by it.

Known answers: the clamped circular plate (q a^4 / 64 D, and Timoshenko and Woinowsky-Krieger's
patch-loaded disc), the clamped square (its open borders clamped: 0.00126532 q a^4 / D, Timoshenko and
Woinowsky-Krieger table 35) and the clamped spherical cap (tests/_plate_reference.py).
"""

import math
from pathlib import Path

import numpy as np
import pytest

import proxygrid as pg
from _plate_reference import cap_reference
from benchmarks import truth as tr

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"
BUNNY = MESHES / "stanford-bunny.obj"


def relative(x, ref):
    return abs(x / ref - 1)


# ------------------------------------------------------------------ flat plates
@pytest.mark.parametrize("b", [2.0, 0.5], ids=["whole disc loaded", "load within a/2"])
def test_the_flat_clamped_disc(b):
    V, F = tr.flat_sheet(400, 1.3, seed=0)
    ref = tr.truth((V, F), [0, 0, 0], [0, 0, -1], 1.0, b, 1.0, levels=(0, 1, 2))
    exact = float(tr.clamped_disc(1.0, min(b, 1.0), 0.0))
    assert ref.asymptotic and 1.0 <= ref.rate <= 2.5
    assert np.all(np.diff(ref.peaks) > 0)  # from below, monotone
    assert relative(ref.peak, exact) < 0.005
    # and the uncertainty it states holds: the error is inside it
    assert abs(ref.peak - exact) <= ref.uncertainty
    assert ref.relative_uncertainty < 0.002
    r = np.linalg.norm(V[ref.vertices, :2], axis=1)
    field = tr.clamped_disc(1.0, min(b, 1.0), r)
    assert np.abs(ref.extrapolated - field).max() <= max(ref.field_uncertainty, 0.005 * exact)
    assert ref.peak_vertex == int(np.argmin(np.linalg.norm(V, axis=1)))


def test_the_issue_method_converges_to_the_same_disc_but_not_monotonely():
    V, F = tr.flat_sheet(400, 1.3, seed=0)
    ref = tr.truth((V, F), [0, 0, 0], [0, 0, -1], 1.0, 2.0, 1.0, levels=(0, 1, 2, 3), method="p1")
    exact = 1 / 64
    assert relative(ref.peaks[-1], exact) < 0.005
    assert abs(ref.peak - exact) <= ref.uncertainty
    assert not ref.asymptotic  # its levels overshoot then come back: no observed order


def test_open_borders_are_clamped():
    # a square sheet wholly inside the sphere: the region is the square, clamped on its open border
    V, F = tr.flat_sheet(200, 0.5, seed=1)
    ref = tr.truth((V, F), [0, 0, 0], [0, 0, -1], 1.0, 5.0, 5.0, levels=(0, 1, 2))
    exact = 0.00126532
    assert relative(ref.peak, exact) < 1e-4
    assert abs(ref.peak - exact) <= ref.uncertainty + 1e-5 * exact  # the table's own six digits
    border = tr.border_vertices(F, len(V))
    assert np.all(ref.at(border) == 0)


# ------------------------------------------------------------------ the spherical cap
def test_the_clamped_spherical_cap():
    V, F = tr.icosphere(4)
    top = V[0] / np.linalg.norm(V[0])
    deform, force = 0.8, 0.4  # chords: the cap's and the load's half-angles alpha, beta
    exact = cap_reference(2 * math.asin(deform / 2), 2 * math.asin(force / 2))
    ref = tr.truth((V, F), V[0], -top, 1.0, force, deform, levels=(0, 1, 2))
    assert ref.asymptotic
    assert np.all(np.diff(ref.peaks) > 0)
    theta = np.arccos(np.clip(V[ref.vertices] @ top / np.linalg.norm(V[ref.vertices], axis=1), -1, 1))
    # the polyhedron (2562 vertices) is not the sphere: within 1 % (it is 0.1 %)
    assert relative(ref.peak, exact.peak) < 0.01
    assert np.abs(ref.extrapolated - exact(theta)).max() < 0.01 * exact.peak
    assert ref.relative_uncertainty < 0.001


# ------------------------------------------------------------------ mesh independence
def test_a_mesh_and_its_subdivision_give_the_same_truth():
    V, F = tr.flat_sheet(300, 1.3, seed=3)
    V[:, 2] = 0.25 * np.sin(1.7 * V[:, 0] + 0.3) * np.cos(1.3 * V[:, 1])  # a curved, irregular surface
    center = V[np.argmin(np.linalg.norm(V[:, :2] - [0.1, 0.05], axis=1))]
    Vs, Fs = tr.subdivide(V, F)
    a = tr.truth((V, F), center, [0, 0, -1], 1.0, 0.4, 1.0, levels=(0, 1, 2))
    b = tr.truth((Vs, Fs), center, [0, 0, -1], 1.0, 0.4, 1.0, levels=(0, 1, 2))
    assert a.asymptotic and b.asymptotic
    assert abs(a.peak - b.peak) <= a.uncertainty + b.uncertainty
    # the coarse mesh's vertices keep their ids in its subdivision: the fields agree there too
    assert np.all(np.isin(a.vertices, b.vertices))
    assert np.abs(a.extrapolated - b.at(a.vertices)).max() <= a.field_uncertainty + b.field_uncertainty
    assert len(b.vertices) > 3 * len(a.vertices)


# ------------------------------------------------------------------ the bunny
@pytest.fixture(scope="module")
def bunny():
    if not BUNNY.exists():
        pytest.skip(f"no {BUNNY}")
    mesh = pg.load_mesh(BUNNY)
    return mesh, tr.bunny_sites(mesh)


def test_the_bunny_sites(bunny):
    mesh, sites = bunny
    V = mesh.welded_vertices
    R = math.sqrt(0.05 * tr.surface_area(V, mesh.welded_faces) / math.pi)
    back, top = sites["back"], sites["head top"]
    assert back["deform_radius"] == pytest.approx(R) and back["force_radius"] == pytest.approx(R / 3)
    assert top["vertex"] == int(np.argmax(V[:, 1]))  # y is the bunny's up axis
    # pushed inward: against the outward normal, toward the inside of the (nearly closed) surface
    for site in (back, top):
        assert site["direction"] @ (V.mean(axis=0) - site["center"]) > 0
    assert back["vertex"] == 18718  # the seeded rule's pick (numpy's default_rng(0)), on the back


def test_the_bunny_back_converges_and_proxygrid_is_within_2_percent(bunny):
    mesh, sites = bunny
    s = sites["back"]
    ref = tr.truth(mesh, s["center"], s["direction"], s["magnitude"], s["force_radius"], s["deform_radius"],
                   levels=(0, 1, 2))
    steps = np.diff(ref.peaks)
    assert np.all(steps > 0)  # monotone
    assert steps[1] < steps[0] / 2  # at least first order
    assert ref.asymptotic and 0.5 <= ref.rate <= 4.0
    assert ref.relative_uncertainty < 0.001
    assert ref.peak == pytest.approx(4.9135e-9, rel=1e-3)
    # the issue's method agrees within its own (larger) uncertainty
    p1 = tr.truth(mesh, s["center"], s["direction"], s["magnitude"], s["force_radius"], s["deform_radius"],
                  levels=(0, 1, 2), method="p1")
    assert abs(p1.peak - ref.peak) <= p1.uncertainty + ref.uncertainty
    err = tr.proxygrid_error(mesh, ref, s["center"], s["direction"], s["magnitude"], s["force_radius"],
                             s["deform_radius"], resolution=65)
    assert err["warnings"] == []
    assert abs(err["peak"]) < 0.02
    assert err["field"] < 0.03


# ------------------------------------------------------------------ what it refuses
def test_it_refuses_what_it_cannot_do():
    V, F = tr.flat_sheet(100, 1.3, seed=0)
    args = ((V, F), [0, 0, 0], [0, 0, -1], 1.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="isotropic"):
        tr.truth(*args, material=(1.0, 1.0, 2.0))
    with pytest.raises(ValueError, match="consecutive"):
        tr.truth(*args, levels=(0, 2, 3))
    with pytest.raises(ValueError, match="method"):
        tr.truth(*args, method="grid")
    with pytest.raises(ValueError, match="direction"):
        tr.truth((V, F), [0, 0, 0], [0, 0, 0], 1.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="inside"):
        tr.truth((V, F), [0, 0, 10], [0, 0, -1], 1.0, 0.5, 1.0)
