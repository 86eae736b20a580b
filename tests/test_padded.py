"""A moving force's padded flattening (proxygrid/pipeline/padded.py, issue 16): made once, reused while the
region stays inside it, exact on a flat piece, and the motion it gives agrees with flattening every
frame's region itself."""

import numpy as np
import pytest
import trimesh

import proxygrid as pg
from proxygrid.pipeline import padded
from proxygrid.pipeline.cut import cut_piece
from proxygrid.pipeline.flatten.piece import flatten_piece
from proxygrid.pipeline.select import prepared, select


def _sphere():
    s = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    return pg.load_mesh((np.asarray(s.vertices), np.asarray(s.faces)), name="sphere")


def _moving(frames):
    r = 0.5
    end = [np.sin(r), 0.0, np.cos(r)]
    return pg.Force({1: [0.0, 0.0, 1.0], 1 + frames: end}, [0, 0, -1], 40.0, r / 3, r)


def _run(mesh, force, frames, monkeypatch=None):
    if monkeypatch is not None:
        monkeypatch.setattr(padded.PaddedMaps, "applies", lambda self: False)
    scene = pg.Scene(mesh, pg.Material(density=1.0, damping=20.0), [force], resolution=33)
    out = [np.asarray(f.displacement) for f in scene.frames(1, frames)]
    return scene, out


def test_a_moving_force_reuses_its_padded_map_and_moves_as_before(monkeypatch):
    mesh, frames = _sphere(), 8
    scene, reused = _run(mesh, _moving(frames), frames)
    # frame 1 is the rest mesh, frame 2 the force's own region; from frame 3 on a wake: a padded map
    # made or reused each frame
    maps = scene._maps
    assert maps.made in (1, 2) and maps.made + maps.reused == frames - 2, (maps.made, maps.reused)
    _, plain = _run(mesh, _moving(frames), frames, monkeypatch)
    for k in range(1, frames):
        peak = np.linalg.norm(plain[k], axis=1).max()
        assert peak > 0
        assert np.linalg.norm(reused[k] - plain[k], axis=1).max() < 0.03 * peak, k  # 0.1 to 1.1 % here


def test_a_region_that_leaves_the_padded_patch_gets_a_new_one():
    mesh = _sphere()
    r = 0.3
    force = pg.Force({1: [0.0, 0.0, 1.0], 13: [np.sin(1.2), 0.0, np.cos(1.2)]}, [0, 0, -1], 40.0, r / 3, r)
    scene, out = _run(mesh, force, 12)
    assert scene._maps.made >= 2 and scene._maps.reused >= 5, (scene._maps.made, scene._maps.reused)
    assert all(np.isfinite(d).all() for d in out)
    assert len(scene._maps.maps) <= padded.PAD_KEEP


@pytest.mark.parametrize("projection", ["conformal", "planar"])
def test_on_a_flat_piece_the_restricted_map_is_the_region_s_own(projection):
    """A plane's conformal maps are similarities: read off a wider patch, placed and scaled, the
    region's (u,v) is the one flattening it alone gives, to round-off."""
    rng = np.random.default_rng(3)
    xy = rng.uniform(-2, 2, (3000, 2))
    tri = trimesh.Trimesh(np.column_stack([xy, np.zeros(len(xy))]),
                          __import__("scipy.spatial", fromlist=["Delaunay"]).Delaunay(xy).simplices, process=False)
    mesh = pg.load_mesh((np.asarray(tri.vertices), np.asarray(tri.faces)), name="plane")
    prep = prepared(mesh)
    state = pg.Force([0.1, -0.2, 0.0], [0, 0, -1], 1.0, 0.2, 0.6).at(1)
    wake = state._replace(center=np.array([-0.1, -0.1, 0.0]), magnitude=0.0)
    states = [state, wake]
    sel = select(prep, states, "sphere")
    cut = cut_piece(prep, sel.pieces[0], sel.shapes, projection=projection, region="sphere")
    own = flatten_piece(cut, states, projection=projection, region="sphere", u_axis=None)
    maps = padded.PaddedMaps(prep, projection=projection, region="sphere", u_axis=None)
    got = maps.flat_for(cut, states)
    assert got is not None and maps.made == 1
    used = np.unique(own.lift_faces)
    assert np.abs(got.lift_uv[used] - own.lift_uv[used]).max() < 1e-9
    assert np.allclose(got.normal, own.normal)


def test_a_padded_map_that_spreads_the_region_unevenly_is_not_reused(monkeypatch):
    """On the bunny's curved head a wider patch's conformal map varies its scale over the region far
    more than PAD_SCALE_SPREAD: each frame flattens its own region, so the motion is exactly that of
    flattening every region."""
    mesh = pg.load_mesh("../shared/meshes/stanford-bunny.obj")
    v = mesh.welded_vertices
    top = v[np.argmax(v[:, 1])]
    r = 0.025
    end = v[np.argmin(np.linalg.norm(v - (top + [r, 0.0, 0.0]), axis=1))]
    force = pg.Force({1: top.tolist(), 7: end.tolist()}, [0, -1, 0], 40.0, r / 3, r)
    seen = []
    spread = padded._scale_spread
    monkeypatch.setattr(padded, "_scale_spread", lambda *a: seen.append(spread(*a)) or seen[-1])
    scene, out = _run(mesh, force, 6)
    assert scene._maps.made >= 1 and scene._maps.reused == 0 and min(seen) > padded.PAD_SCALE_SPREAD
    _, plain = _run(mesh, force, 6, monkeypatch)
    for a, b in zip(out, plain, strict=True):
        np.testing.assert_array_equal(a, b)
