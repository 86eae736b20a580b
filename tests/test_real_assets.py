"""Real assets (issue 15): many pieces, layers and folds move as one surface, and nothing is silent.

The cases are generated (tests/_layered_assets.py): a skin with eyes and a tooth, a body with a strap, a
thin limb with a strap round it, two overlapping sheets, a sheet folded over itself. Each poke is
scaled so its peak is a fifth of the deformation radius R; the figures are those of
`benchmarks.asset_checks` (crack ratio, flipped triangles, the layer figure, the vertex nearest the
force center, motion outside the region).
"""

import numpy as np
import pytest
import trimesh

import proxygrid as pg
import _layered_assets as _assets
from benchmarks.asset_checks import Poke, checks, displacement, force_of

CASES = {
    # name, poke: the warning expected (None: none)
    ("sphere_with_eyes", 0): "a closed piece of 162 vertices .* made to follow the surface it sits on",
    ("sphere_with_eyes", 1): "a closed piece of 162 vertices .* made to follow the surface it sits on",
    ("sphere_with_eyes", 2): "a closed piece of 8 vertices .* made to follow the surface it sits on",
    ("body_with_strap", 0): "lies on a solved piece as a layer .* made to follow",
    ("body_with_strap", 1): None,
    ("limb_with_strap", 0): "lies on a solved piece as a layer .* made to follow",
    ("overlapping_sheets", 0): "lies on a solved piece as a layer .* made to follow",
    ("overlapping_sheets", 1): "lies on a solved piece as a layer .* made to follow",
    ("folded_patch", 0): None,
}


@pytest.fixture(scope="module")
def meshes():
    return {name: getattr(_assets, name)() for name in {n for n, _ in CASES}}


@pytest.mark.parametrize("case", list(CASES), ids=[f"{n}-{k}" for n, k in CASES])
def test_pieces_and_layers_move_as_one_surface(case, meshes):
    name, k = case
    (v, f), pokes = meshes[name]
    poke = pokes[k]
    d, _, notes = displacement(v, f, poke, 33)
    c = checks(v, f, poke, d, notes=notes)
    top = np.linalg.norm(d, axis=1).max()
    assert top == pytest.approx(0.2 * poke.radius, rel=1e-9)
    assert c.crack < 1.0, c
    assert c.flips == 0, c
    assert c.layer < 0.1, c
    assert c.nearest >= 0.5, c
    assert c.outside == 0.0, c
    expected = CASES[case]
    if expected is None:
        assert notes == []
    else:
        import re

        assert len(notes) == 1 and re.search(expected, notes[0]), notes


def _outside_of(points, vertices, faces):
    """Signed distance of points from the closed surface (positive outside), by the closest point."""
    from proxygrid.pipeline.closest import closest_on_surface

    near = closest_on_surface(points, vertices, faces)
    p = vertices[faces[near.face]]
    foot = np.einsum("ij,ijk->ik", near.bary, p)
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return np.sign(np.einsum("ij,ij->i", points - foot, normal)) * np.sqrt(near.d2)


def test_the_strap_moves_with_the_body_not_through_it(meshes):
    """Pushed on the strap, the body under it dents as much: the strap stays outside the body."""
    (v, f), pokes = meshes["body_with_strap"]
    poke = pokes[0]
    d, _, _ = displacement(v, f, poke, 33)
    n_body = 2562  # the icosphere's vertices and faces come first
    body_faces = f[: 20 * 4**4]
    strap = np.arange(n_body, len(v))
    inside = strap[np.linalg.norm(v[strap] - poke.center, axis=1) < poke.radius]
    assert (_outside_of(v[inside], v, body_faces) > 0).all()  # at rest
    assert (_outside_of(v[inside] + d[inside], v + d, body_faces) > 0).all()  # pushed
    assert np.abs(d[inside]).max() > 0.5 * np.abs(d).max()


def test_a_scene_carries_followers_in_time(meshes):
    """The eyes ride with the skin frame by frame; the warning comes once per condition."""
    from proxygrid.pipeline.closest import closest_on_surface

    (v, f), pokes = meshes["sphere_with_eyes"]
    poke = pokes[0]
    scene = pg.Scene((v, f), pg.Material(damping=4.0), [force_of(poke, 0.02)], resolution=17)
    with pytest.warns(pg.ProxygridWarning, match="made to follow") as caught:
        frames = list(scene.frames(1, 6))
    assert len(caught) == 1  # both eyes are the same condition
    eyes = np.arange(2562, 2562 + 2 * 162)
    skin = f[: 20 * 4**4]
    near = closest_on_surface(v[eyes], v, skin)

    def under(d):  # the skin's motion at each eye vertex's closest point on it
        return np.einsum("ij,ijk->ik", near.bary, d[skin[near.face]])

    for fr in frames[1:]:
        peak = np.abs(fr.displacement).max()
        assert peak > 0
        assert np.abs(fr.displacement[eyes] - under(fr.displacement)).max() < 0.1 * peak
        assert len(fr.stats["followed"]) == 2
    static = scene.static(6).displacement
    assert np.abs(static[eyes] - under(static)).max() < 0.1 * np.abs(static).max()


def test_a_fold_under_every_map_is_split_and_solved(monkeypatch, meshes):
    """A patch that folds under every map (here: made to, for the whole patch) is split where it turns
    over; the base is solved and the flap follows it, and the vertex under the force moves."""
    from proxygrid.pipeline import run as pipeline
    from proxygrid._errors import FoldError

    real = pipeline.flatten_piece
    whole = {}

    def folding(cut, *args, **kwargs):
        n = len(cut.piece.faces)
        whole.setdefault("faces", n)
        if n == whole["faces"]:
            raise FoldError("faces: the patch folds: the conformal map flips 9 of 99 triangles")
        return real(cut, *args, **kwargs)

    monkeypatch.setattr(pipeline, "flatten_piece", folding)
    (v, f), pokes = meshes["folded_patch"]
    poke = pokes[0]
    d, _, notes = displacement(v, f, poke, 33)
    c = checks(v, f, poke, d, notes=notes)
    assert c.nearest >= 0.5 and c.outside == 0.0 and c.flips == 0, c
    assert any("made to follow" in n for n in notes), notes
    flap = v[:, 2] > 0.009
    base = v[:, 2] < 0.001
    # the flap rides on the base: under the force both dent by the same amount
    at = np.abs(v[:, 0]) + np.abs(v[:, 1]) < 0.05
    assert np.abs(d[flap & at, 2].mean() - d[base & at, 2].mean()) < 0.1 * np.abs(d).max()


SHARED = "../shared/meshes"


def _shared_rows(name, count):
    from proxygrid import load_mesh
    from benchmarks.asset_checks import pokes
    from proxygrid.topology import border_edges

    mesh = load_mesh(f"{SHARED}/{name}.obj")
    v, f = mesh.welded_vertices, mesh.welded_faces
    rim = v[np.unique(border_edges(f, len(v)))]
    rows = []
    for poke in pokes(v, f, 15, count):
        d, _, notes = displacement(v, f, poke, 33)
        near_rim = rim.size > 0 and np.linalg.norm(rim - poke.center, axis=1).min() < 0.3 * poke.radius
        rows.append((checks(v, f, poke, d, notes=notes), near_rim))
    return rows


def _assert_shared(name, count):
    for c, near_rim in _shared_rows(name, count):
        assert c.outside == 0.0 and c.layer < 0.1, c
        if name in ("stanford-bunny", "spot"):  # dense meshes with no open border near the pokes
            assert c.crack < 1.0 and c.flips == 0 and c.nearest >= 0.5, c
        elif not near_rim:  # a mesh's own open border is clamped (docs/guide.md, "not good at")
            assert c.nearest >= 0.5, c


@pytest.mark.parametrize("name", ["stanford-bunny", "spot", "suzanne", "teapot"])
def test_shared_meshes_at_seeded_positions(name):
    _assert_shared(name, 4)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stanford-bunny", "spot", "suzanne", "teapot"])
def test_shared_meshes_at_twenty_seeded_positions(name):
    _assert_shared(name, 20)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
@pytest.mark.parametrize("name", ["sphere_with_eyes", "body_with_strap"])
def test_followers_do_not_depend_on_the_units(name, scale, meshes):
    (v, f), pokes = meshes[name]
    p = pokes[0]
    d1, _, notes1 = displacement(v, f, p, 33)
    scaled = type(p)(p.center * scale, p.direction, p.radius * scale)
    ds, _, notes = displacement(v * scale, f, scaled, 33)
    assert len(notes) == len(notes1) == 1 and "made to follow" in notes[0]
    # the same dent within 1 % of its peak (a symmetric mesh: ties broken by round-off move the grid a little)
    np.testing.assert_allclose(ds / scale, d1, rtol=0, atol=1e-2 * np.abs(d1).max())


def test_a_cloud_of_chips_on_a_sheet_rides_with_it_and_warns_once():
    """Sixty tiny closed pieces (chips, seeds, sequins) lying on a sheet inside the sphere: each follows
    the sheet, the warning comes once for the condition while the report lists every chip."""
    import warnings

    v, f = _assets._grid_sheet(-1, 1, -1, 1, 41)
    chip = trimesh.creation.icosphere(subdivisions=0, radius=0.004)
    rng = np.random.default_rng(3)
    spots = rng.uniform(-0.3, 0.3, size=(60, 2))
    parts = [(v, f)] + [(chip.vertices + [x, y, 0.005], chip.faces) for x, y in spots]
    mesh = _assets._join(*parts)
    poke = Poke(np.zeros(3), [0, 0, -1.0], 0.5)
    report = pg.DeformReport()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = pg.deform(mesh, [force_of(poke, 1.0)], resolution=33, report=report)
    d = out - mesh[0]
    assert len(report.followed) == 60 and report.skipped == []
    assert len([w for w in caught if issubclass(w.category, pg.ProxygridWarning)]) == 1
    c = checks(mesh[0], mesh[1], poke, d)
    assert c.crack < 1 and c.flips == 0 and c.outside == 0.0, c
    # every chip moves as the sheet under its center
    from proxygrid.pipeline.closest import closest_on_surface

    near = closest_on_surface(np.column_stack([spots, np.zeros(60)]), v, f)
    under = np.einsum("ij,ijk->ik", near.bary, d[f[near.face]])
    chips = d[len(v):].reshape(60, 12, 3).mean(axis=1)
    assert np.abs(chips - under).max() < 0.05 * np.abs(d).max()
