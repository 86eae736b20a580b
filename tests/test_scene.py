"""Scenes in time (DESIGN.md "Time" and "Skip what a scene doesn't need")."""

import numpy as np
import pytest

import proxygrid as pg
from proxygrid import Force, Material, Scene, SceneError, deform
from proxygrid.scene.scene import SKIP_REST, SKIP_SETTLED, SKIP_START

from _sheets import sheet


MESH = sheet()


def held(magnitude=50.0, center=(0.0, 0.0, 0.0), radius=0.5):
    return Force(center=list(center), direction=[0, 0, -1], magnitude=magnitude, force_radius=radius / 2,
                 deform_radius=radius)


def peaks(scene, first, last):
    return np.array([np.abs(f.displacement).max() for f in scene.frames(first, last)])


def test_substeps_divide_the_frame_exactly():
    assert Scene(MESH, fps=24, dt=1 / 240).substeps == 10
    s = Scene(MESH, fps=24, dt=0.01)
    assert s.substeps == 5 and s.substep == pytest.approx(1 / 120, rel=1e-15)


def test_ramped_magnitude_moves_the_region_monotonically_until_the_last_key():
    f = held(magnitude={1: 0.0, 12: 80.0})
    scene = Scene(MESH, Material(density=1.0, damping=40.0), [f], resolution=21)
    mags = np.array([np.linalg.norm(fr.displacement, axis=1) for fr in scene.frames(1, 12)])
    assert mags[-1].max() > 0
    step = np.diff(mags, axis=0)  # every vertex, frame to frame
    assert step.min() >= -1e-12 * mags.max()
    assert np.all(np.diff(mags.max(axis=1)) > 0)


@pytest.mark.parametrize("scheme, order", [("euler", 1.0), ("newmark", 2.0)])
def test_frame_converges_in_dt_at_the_scheme_order(scheme, order):
    f = held(magnitude={1: 0.0, 2: 60.0, 4: 20.0})
    results = []
    # (a heavy, damped sheet, so that these dt are in the asymptotic range)
    for dt in (1 / 768, 1 / 1536, 1 / 3072, 1 / 6144):
        scene = Scene(MESH, Material(density=100.0, damping=50.0), [f], dt=dt, scheme=scheme, resolution=17)
        results.append(list(scene.frames(5, 5))[0].displacement)
    e = [np.abs(results[i] - results[i + 1]).max() for i in range(3)]
    observed = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    print(scheme, "observed orders", observed)
    assert np.all(np.abs(observed - order) < 0.1)


def test_moving_force_switched_off_leaves_every_vertex_at_rest():
    f = Force(center={1: [-0.4, 0.0, 0.0], 20: [0.4, 0.1, 0.0]}, direction=[0, 0, -1],
              magnitude={1: 0.0, 3: 100.0, 20: 100.0, 21: 0.0}, force_radius=0.15, deform_radius=0.4)
    scene = Scene(MESH, Material(density=1.0, damping=30.0), [f], resolution=21)
    frames = list(scene.frames(1, 90))
    peak = max(np.abs(fr.displacement).max() for fr in frames)
    assert peak > 0
    # the region followed the force: vertices near both ends moved at some point
    moved = np.zeros(len(MESH[0]), bool)
    for fr in frames:
        moved |= np.linalg.norm(fr.displacement, axis=1) > 0
    xs = MESH[0][moved, 0]
    assert xs.min() < -0.6 and xs.max() > 0.6
    assert np.abs(frames[-1].displacement).max() <= 1e-6 * peak
    assert np.array_equal(frames[-1].vertices, MESH[0])


def test_frames_up_to_start_frame_are_the_rest_mesh_and_cost_nothing():
    scene = Scene(MESH, Material(damping=5.0), [held()], start_frame=5, resolution=17)
    frames = list(scene.frames(1, 7))
    for fr in frames[:5]:
        assert fr.stats["solves"] == 0 and fr.stats["skipped"] == SKIP_START
        assert np.array_equal(fr.vertices, MESH[0])
    assert frames[5].stats["solves"] == scene.substeps
    assert np.abs(frames[5].displacement).max() > 0


def test_solves_only_while_something_moves():
    f = held(magnitude={9: 0.0, 10: 60.0, 20: 60.0, 21: 0.0})
    scene = Scene(MESH, Material(density=1.0, damping=60.0), [f], resolution=17)
    frames = list(scene.frames(1, 100))
    solves = np.array([fr.stats["solves"] for fr in frames])
    reasons = [fr.stats["skipped"] for fr in frames]
    assert np.all(solves[:9] == 0) and reasons[0] == SKIP_START and set(reasons[1:9]) == {SKIP_REST}
    assert np.all(solves[9:12] > 0)  # frames 10-12 move
    # every frame moves while the force is on; after its release the sheet settles back to rest
    # well before frame 100, and from then on nothing is solved
    assert np.all(solves[9:21] == scene.substeps)
    last_solve = int(np.flatnonzero(solves).max()) + 1
    assert last_solve < 80
    assert set(reasons[last_solve:]) == {SKIP_REST}
    assert np.abs(frames[-1].displacement).max() == 0
    summary = scene.summary()
    assert summary["frames"] == 100
    assert summary["solves"] == solves.sum()
    assert sum(summary["skipped"].values()) == int(np.sum(solves == 0))
    print("solves", summary["solves"], "skipped", summary["skipped"])


@pytest.mark.parametrize("scheme", ["generalized-alpha", "euler"])  # (newmark keeps its stiffest modes ringing)
def test_held_load_settles_to_the_static_solution_with_one_factorization(scheme):
    f = held(magnitude=40.0)
    scene = Scene(MESH, Material(density=1.0, damping=80.0), [f], resolution=21, scheme=scheme)
    frames = list(scene.frames(1, 60))
    assert frames[-1].stats["skipped"] == SKIP_SETTLED
    # one grid, one stepper factorization (plus the static checks) for the whole run
    assert frames[1].stats["factorizations"] == 1
    assert all(fr.stats["factorizations"] <= 1 for fr in frames[2:])
    static = scene.static(60)
    ref = deform(MESH, [f], Material(), resolution=21) - MESH[0]
    assert np.abs(static.displacement - ref).max() <= 1e-12 * np.abs(ref).max()
    assert np.abs(frames[-1].displacement - ref).max() <= 1e-6 * np.abs(ref).max()


def test_touching_forces_share_a_grid_and_separate_ones_do_not():
    a = held(center=(-0.3, 0, 0), radius=0.3)
    b = held(center=(0.2, 0, 0), radius=0.3)
    c = held(center=(0.0, 0.7, 0), radius=0.2)
    scene = Scene(MESH, Material(damping=5.0), [a, b, c], resolution=17)
    fr = scene.frame(2)
    assert len(fr.stats["grids"]) == 2


def test_an_earlier_frame_recomputes_from_the_start_and_a_later_one_continues():
    f = Force(center={1: [-0.3, 0, 0], 10: [0.3, 0, 0]}, direction=[0, 0, -1], magnitude=50.0,
              force_radius=0.1, deform_radius=0.35)
    scene = Scene(MESH, Material(damping=5.0), [f], resolution=17)
    first = {fr.number: fr.displacement for fr in scene.frames(1, 8)}
    again = scene.frame(5).displacement
    assert np.array_equal(again, first[5])
    skipped_ahead = Scene(MESH, Material(damping=5.0), [f], resolution=17).frame(8).displacement
    assert np.array_equal(skipped_ahead, first[8])


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"fps": 0}, "fps=0"),
        ({"dt": -1.0}, "dt=-1.0"),
        ({"scheme": "rk4"}, "scheme='rk4'"),
        ({"start_frame": 1.5}, "start_frame=1.5"),
        ({"resolution": 2}, "resolution=2"),
        ({"forces": ["push"]}, "forces[0]"),
    ],
)
def test_bad_options_name_the_option(kwargs, words):
    with pytest.raises(SceneError, match=words.replace("[", r"\[").replace("]", r"\]")):
        Scene(MESH, **kwargs)


def test_readme_scene_example(tmp_path):
    """The Scene example of docs/guide.md, on the default scheme and substep: about 7.75e-04 left 20 frames after
    the release (0.59 % of the push's peak 0.132), 282 solves (7.02e-04 while the load's edge counted whole nodes,
    before the load took each node's part of the force's ball; 8.02e-04 while a frame's load was held over its
    substeps; 9.07e-04 before
    issue 16: the moving force's padded flattening is reused, 8.22e-04, and the wake's older spheres are
    merged into a capsule; during the push they agree to 0.3 to 3 % of the peak; Newmark at 1/9600 s
    leaves 4.98e-4 (1.36e-3 before), a difference of 0.16 % of the push's peak)."""
    import proxygrid as pg

    mesh = pg.load_mesh("data/sheet.obj")
    finger = pg.Force(center={1: [-0.5, 0, 0], 24: [0.5, 0, 0]}, direction=[0, 0, -1],
                      magnitude={1: 0, 6: 400, 24: 400, 28: 0}, force_radius=0.15, deform_radius=0.45)
    scene = pg.Scene(mesh, pg.Material(density=1.0, damping=6.0), [finger], fps=24)
    for frame in scene.frames(1, 48):
        pg.save_mesh(tmp_path / f"sheet.{frame.number:04d}.obj", mesh, frame.vertices)
    assert abs(np.abs(frame.displacement).max() / 7.751e-04 - 1) < 0.02
    assert scene.summary()["solves"] == 282
    assert len(list(tmp_path.glob("sheet.*.obj"))) == 48


def test_a_closed_piece_inside_the_sphere_follows_the_surface():
    import trimesh

    v, f = MESH
    blob = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    both = (np.vstack([v, blob.vertices + [0.0, 0.0, 0.06]]), np.vstack([f, blob.faces + len(v)]))
    scene = Scene(both, Material(damping=5.0), [held(radius=0.4)], resolution=17)
    with pytest.warns(pg.ProxygridWarning, match="a closed piece of 162 vertices .* made to follow"):
        fr = scene.frame(2)
    assert len(fr.stats["followed"]) == 1 and fr.stats["unmoved"] == []
    d = fr.displacement
    lowest = len(v) + int(np.argmin(both[0][len(v):, 2]))
    assert abs(d[lowest, 2] - d[: len(v), 2].min()) <= 0.05 * np.abs(d).max()
    assert np.abs(d[len(v):]).max() > 0.5 * np.abs(d[: len(v)]).max()
    assert scene.static(2).stats["followed"] == fr.stats["followed"]


