"""Plastic behaviour and the kinds of force (issue 9)."""

import numpy as np
import pytest
import trimesh

import proxygrid as pg
from proxygrid import Force, Material, Scene, SceneError

from _sheets import sheet


MESH = sheet(41)
V = MESH[0]


def pulse(magnitude=60.0, on=(2, 12)):
    """A force pressed in over frames on[0]..on[1], then released."""
    a, b = on
    return Force([0.0, 0.0, 0.0], [0, 0, -1], {a - 1: 0.0, a: magnitude, b: magnitude, b + 1: 0.0}, 0.2, 0.5)


def run(material, frames=70, force=None):
    scene = Scene(MESH, material, [force or pulse()], resolution=25)
    out = list(scene.frames(1, frames))
    peak = max(np.linalg.norm(f.displacement, axis=1).max() for f in out)
    return out, peak


def test_below_the_yield_a_push_leaves_no_trace():
    out, peak = run(Material(density=1.0, damping=40.0, yield_limit=0.5, creep=5.0))
    assert peak < 0.5 * 0.5  # stayed below the yield everywhere
    assert np.linalg.norm(out[-1].displacement, axis=1).max() <= 1e-9 * peak


def test_above_the_yield_a_dent_stays_and_grows_with_creep_and_time_held():
    dents = {}
    for creep, held in ((2.0, 12), (8.0, 12), (8.0, 24)):
        out, peak = run(Material(density=1.0, damping=40.0, yield_limit=0.02, creep=creep),
                        frames=90, force=pulse(on=(2, held)))
        final = out[-1].displacement
        dents[creep, held] = np.linalg.norm(final, axis=1).max()
        assert dents[creep, held] > 1e-3 * peak
        # settled: the last frames no longer move, the dent stays
        assert np.abs(out[-1].displacement - out[-5].displacement).max() <= 1e-6 * peak
        # local and crack-free like any deformation: nothing outside the deformation radius moved
        moved = np.linalg.norm(final, axis=1) > 0
        assert np.all(np.linalg.norm(V[moved], axis=1) < 0.5)
    print("dent depth by (creep, frames held):", dents)
    assert dents[2.0, 12] < dents[8.0, 12] < dents[8.0, 24]


def test_the_dent_is_in_the_written_mesh(tmp_path):
    out, _ = run(Material(density=1.0, damping=40.0, yield_limit=0.02, creep=8.0), frames=60)
    mesh = pg.load_mesh(MESH)
    path = tmp_path / "dented.obj"
    pg.save_mesh(path, mesh, out[-1].vertices)
    back = pg.load_mesh(path)
    assert np.allclose(back.vertices, out[-1].vertices, atol=1e-9)
    assert np.abs(back.vertices - V).max() > 1e-4


def test_zero_creep_is_the_elastic_body_bit_for_bit():
    a, _ = run(Material(density=1.0, damping=20.0), frames=30)
    b, _ = run(Material(density=1.0, damping=20.0, yield_limit=0.01, creep=0.0), frames=30)
    for fa, fb in zip(a, b, strict=True):
        assert np.array_equal(fa.vertices, fb.vertices)


def test_plasticity_fields_are_checked():
    with pytest.raises(SceneError, match="creep"):
        Material(creep=-1.0)
    with pytest.raises(SceneError, match="yield_limit"):
        Material(yield_limit={1: 0.1, 5: -0.2})


def test_a_line_force_matches_many_small_sphere_forces_along_its_segment():
    a, b = np.array([-0.3, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
    r, R, p = 0.06, 0.45, 1.0
    line = Force(a, [0, 0, -1], p, r, R, kind="line", end=b)
    d_line = pg.deform(MESH, [line], resolution=65) - V
    # sphere forces of the same force radius every s along the segment, each with its share p s / 2r
    s = r / 40
    n = int(round(np.linalg.norm(b - a) / s)) + 1
    discs = [Force(a + t * (b - a), [0, 0, -1], p * s / (2 * r), r, R) for t in np.linspace(0, 1, n)]
    d_discs = pg.deform(MESH, discs, resolution=65) - V
    peak = np.abs(d_line).max()
    diff = np.abs(d_line - d_discs).max() / peak
    print(f"line vs {n} discs: peak {peak:.4g} vs {np.abs(d_discs).max():.4g}, field difference {diff:.2%} of the peak")
    assert diff < 0.03
    # the capsule: nothing farther than R from the segment moved, and the ends are covered
    moved = np.linalg.norm(d_line, axis=1) > 0
    t = np.clip((V - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    dist = np.linalg.norm(V - (a + t[:, None] * (b - a)), axis=1)
    assert np.all(dist[moved] < R)
    assert moved[np.argmin(np.linalg.norm(V - [0.6, 0.0, 0.0], axis=1))]


def test_a_radial_force_pushes_along_the_surface_normal():
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[64, 64])
    v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    pole = int(np.argmax(v[:, 2]))
    force = Force(v[pole], None, 1.0, 0.2, 0.4, kind="radial")
    d = pg.deform((v, f), [force], u_axis=[1, 0, 0]) - v
    peak = np.linalg.norm(d, axis=1).max()
    n0 = v[pole] / np.linalg.norm(v[pole])
    assert d[pole] @ n0 > 0.99 * peak  # outward: it inflates
    assert np.linalg.norm(d[pole] - (d[pole] @ n0) * n0) <= 1e-6 * peak
    inward = pg.deform((v, f), [Force(v[pole], None, -1.0, 0.2, 0.4, kind="radial")], u_axis=[1, 0, 0]) - v
    assert np.allclose(inward, -d, atol=1e-12 * peak)


def test_force_kind_and_end_are_checked():
    with pytest.raises(SceneError, match="kind"):
        Force([0, 0, 0], [0, 0, 1], 1.0, 0.1, 0.2, kind="cone")
    with pytest.raises(SceneError, match="end"):
        Force([0, 0, 0], [0, 0, 1], 1.0, 0.1, 0.2, kind="line")
    with pytest.raises(SceneError, match="end"):
        Force([0, 0, 0], [0, 0, 1], 1.0, 0.1, 0.2, end=[1, 0, 0])
    with pytest.raises(pg.ProxygridError, match="box"):
        pg.deform(MESH, [Force([0, 0, 0], [0, 0, 1], 1.0, 0.1, 0.2, kind="line", end=[0.2, 0, 0])], region="box")


def test_a_moving_line_force_returns_to_rest():
    f = Force({1: [-0.5, -0.2, 0.0], 15: [-0.1, -0.2, 0.0]}, [0, 0, -1], {1: 0.0, 3: 80.0, 15: 80.0, 16: 0.0},
              0.08, 0.3, kind="line", end={1: [-0.5, 0.2, 0.0], 15: [-0.1, 0.2, 0.0]})
    scene = Scene(MESH, Material(density=1.0, damping=40.0), [f], resolution=21)
    out = list(scene.frames(1, 80))
    peak = max(np.abs(fr.displacement).max() for fr in out)
    assert peak > 0
    assert np.abs(out[-1].displacement).max() <= 1e-6 * peak


def test_a_scene_refuses_a_line_force_in_a_box_region_up_front():
    line = Force([0, 0, 0], [0, 0, 1], 1.0, 0.1, 0.2, kind="line", end=[0.2, 0, 0])
    with pytest.raises(SceneError, match=r"forces\[0\].*region='sphere'"):
        Scene(MESH, forces=[line], region="box")
