"""Scenes on the default scheme, generalized-alpha (issue 20): its defaults, the issue's release test
through a Scene, plasticity, a moving force's state carried with its acceleration, rho_inf = 1 as
newmark, and rho_inf from the API, the command line and scene files."""

import textwrap

import numpy as np
import pytest
from test_cli import assert_error_line, proxygrid

import proxygrid as pg
import solver
from _sheets import sheet, write_sheet
from benchmarks import study_galpha as release
from benchmarks.study_time_order import keyed_release_reference
from proxygrid.registry import DEFAULT_DT, DEFAULT_SCHEME

GA = "generalized-alpha"


def test_the_default_is_generalized_alpha_at_rho_inf_0_6_and_6_substeps():
    v, f = sheet(9, 1.0)
    scene = pg.Scene((v, f))
    assert (scene.scheme, scene.rho_inf) == (GA, solver.DEFAULT_RHO_INF) == (DEFAULT_SCHEME, 0.6)
    assert scene.substeps == 6 and scene.substep == pytest.approx(1 / 144, rel=1e-15) and scene.dt == DEFAULT_DT
    # what benchmarks/study_galpha.py recommends is the default
    assert release.RECOMMENDED == (scene.rho_inf, scene.substeps)
    assert pg.Scene((v, f), scheme="euler").rho_inf is None


# ----------------------------------------------------------- release test
def _release_scene(**options):
    """The issue's release test as a Scene: the study's 33 x 33 plate is the box of a lattice whose
    vertices are the grid's nodes (h = 1/32), a pressure of 1 on every node over frames 1 to 6."""
    v, f = sheet(65, 1.0)
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, 1], {6: 1.0, 7: 0.0}, force_radius=0.75, deform_radius=0.5)
    material = pg.Material(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
    with pytest.warns(pg.ProxygridWarning, match="force radius"):
        scene = pg.Scene((v, f), material, [force], start_frame=0, spacing=1 / 32, projection="planar",
                         region="box", u_axis=[1, 0, 0], **options)
    centre = int(np.argmin(np.linalg.norm(v, axis=1)))
    return scene, centre


def _keyed_loads(substeps: int):
    """The release test's load at every substep time, as a Scene reads its keys {6: 1, 7: 0}: 1 up to
    frame 6, linear to 0 at frame 7 (DESIGN.md: loads at each substep's own time), frames 1 to FRAMES."""
    for k in range(1, release.FRAMES + 1):
        t = (k - 1) + np.arange(1, substeps + 1) / substeps
        yield [np.full((release.N, release.N, 1), float(np.clip(7.0 - tj, 0.0, 1.0))) for tj in t]


def test_the_release_test_through_a_scene_on_its_defaults():
    """At the default scheme, rho_inf and substep the Scene keeps >= 0.98 of the true amplitude over
    frames 25 to 48 with a worst frame error under 5 % of the peak (against the exact solution in time of
    the same grid under the load its keys describe: 0.989 kept, 0.030; 0.987 and 0.037 while a frame's
    load was held over its substeps, against the step that made), and it is the stepper's own run under
    the load at every substep's time (`Stepper.march`), the load on from the start (`jump_load`)."""
    scene, centre = _release_scene()
    series = np.array([fr.displacement[centre, 2] for fr in scene.frames(1, release.FRAMES)])
    assert scene.frame(release.FRAMES).stats["grids"][0].shape == (33, 33)  # the study's grid
    kept, error = release.metrics(series, keyed_release_reference())
    print(f"release through a Scene: kept {kept:.4f}, worst frame error {error:.4f} of the peak")
    assert kept >= 0.98 and error < 0.05
    st = solver.Stepper((release.N, release.N, 1), release.H, release.MATERIAL, (1.0 / release.FPS) / scene.substeps,
                        scheme=GA, rho_inf=scene.rho_inf)
    st.jump_load(np.ones((release.N, release.N, 1)))
    stepper = np.array([st.march(loads)[release.CENTRE][0] for loads in _keyed_loads(scene.substeps)])
    assert np.abs(series - stepper).max() <= 1e-9 * np.abs(stepper).max()


def test_the_release_test_through_a_scene_with_backward_euler_loses_the_wobble():
    """The table's first row through the Scene: euler at 1/240 s keeps about 0.73 (0.734 against the
    keyed load's exact solution; 0.726 against the step while loads were held over a frame)."""
    scene, centre = _release_scene(scheme="euler", dt=1 / 240)
    series = np.array([fr.displacement[centre, 2] for fr in scene.frames(1, release.FRAMES)])
    kept, error = release.metrics(series, keyed_release_reference())
    print(f"euler through a Scene: kept {kept:.4f}, worst frame error {error:.4f}")
    assert kept == pytest.approx(0.734, abs=0.005) and error > 0.3


# ------------------------------------------------------ the other schemes
def test_rho_inf_1_is_newmark_through_a_scene():
    """A held force that ramps up and lets go, with plasticity and slopes that change (a new stepper,
    the state moved onto it): generalized-alpha at rho_inf = 1 and newmark agree to round-off. (Onto a
    new grid the carried acceleration is not the new grid's equilibrium, and there the two differ.)"""
    v, f = sheet(41, 1.0)
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], {1: 0.0, 4: 60.0, 12: 60.0, 14: 0.0},
                     force_radius=0.2, deform_radius=0.5)
    material = pg.Material(density=1.0, damping=1.0, yield_limit=0.01, creep=3.0, su0={1: 0.0, 8: 0.05})
    runs = []
    for options in ({"scheme": GA, "rho_inf": 1.0}, {"scheme": "newmark"}):
        scene = pg.Scene((v, f), material, [force], resolution=21, projection="planar", **options)
        runs.append(np.array([fr.displacement for fr in scene.frames(1, 20)]))
    assert np.abs(runs[0]).max() > 0
    assert np.abs(runs[0] - runs[1]).max() <= 1e-9 * np.abs(runs[1]).max()


def _plastic_press(**options):
    """The deepest press (frame 12) and the groove left (frame 40) of a plastic sheet, and the last
    frame's motion."""
    v, f = sheet(41, 1.0)
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], {1: 0.0, 4: 80.0, 12: 80.0, 14: 0.0},
                     force_radius=0.2, deform_radius=0.5)
    material = pg.Material(density=1.0, damping=3.0, yield_limit=0.02, creep=4.0)
    scene = pg.Scene((v, f), material, [force], resolution=21, projection="planar", **options)
    z = {fr.number: fr.displacement[:, 2].copy() for fr in scene.frames(1, 40)}
    return -z[12].min(), -z[40].min(), np.abs(z[40] - z[39]).max()


def test_plasticity_on_generalized_alpha():
    """A plastic press held and let go. On the defaults a groove stays;
    at 1/1440 s generalized-alpha and newmark agree within 1 %. The flow at the frame ends makes the
    depths sensitive to the substep for every scheme (docs/solver.md, "Time schemes"): on the defaults the press
    is 22 % and the groove 34 % deeper than converged (backward Euler at 1/240 s: 17 % and 34 %)."""
    press, groove, moving = _plastic_press()
    fine = _plastic_press(dt=1 / 1440)
    ref = _plastic_press(scheme="newmark", dt=1 / 1440)
    print(f"plastic: press {press:.5f} groove {groove:.5f}; at 1/1440 s {fine[:2]}; newmark {ref[:2]}")
    assert 0.1 * press < groove < 0.9 * press and np.isfinite(moving)
    assert abs(fine[0] / ref[0] - 1) < 0.01 and abs(fine[1] / ref[1] - 1) < 0.01
    assert abs(press / ref[0] - 1) < 0.25 and abs(groove / ref[1] - 1) < 0.4


# --------------------------------------------------- a moving force's state
def test_a_force_moving_every_frame_stays_near_the_converged_motion():
    """A new grid every frame, the state (q, v and the acceleration) carried through the mesh: on the
    defaults every frame is within 15 % of the peak of newmark at 1/1440 s (measured 11 %; restarting
    the acceleration consistently on each new grid instead grows without bound at this substep)."""
    v, f = sheet(41, 1.0)
    force = pg.Force({1: [-0.5, 0, 0], 24: [0.5, 0, 0]}, [0, 0, -1], {1: 0, 6: 400, 24: 400, 28: 0},
                     force_radius=0.15, deform_radius=0.45)
    material = pg.Material(density=1.0, damping=6.0)
    runs = []
    for options in ({}, {"scheme": "newmark", "dt": 1 / 1440}):
        scene = pg.Scene((v, f), material, [force], **options)
        runs.append(np.array([fr.displacement for fr in scene.frames(1, 36)]))
    got, ref = runs
    peak = np.abs(ref).max()
    worst = np.abs(got - ref).max(axis=(1, 2)) / peak
    print("moving force: worst frame error", worst.max(), "at frame", 1 + int(worst.argmax()))
    assert worst.max() < 0.15 and abs(np.abs(got).max() / peak - 1) < 0.05


def _nudged_scene(nudge: float):
    """A force held near the centre, moved by ``nudge`` at frame 11 (a new grid, the state carried)."""
    v, f = sheet(61, 1.0)
    c = np.array([0.02, -0.01, 0.0])
    center = {10: c.tolist(), 11: (c + [nudge, 0, 0]).tolist()}
    force = pg.Force(center, [0, 0, -1], {1: 0.0, 5: 50.0}, force_radius=0.2, deform_radius=0.5)
    return pg.Scene((v, f), pg.Material(density=1.0, damping=0.5), [force], projection="planar", resolution=33)


def test_the_carry_over_keeps_the_acceleration():
    """Moving the force by 1e-10 at frame 11 builds a new grid; the acceleration carried onto it through
    the mesh is a kick of at most 5 times the largest acceleration of the unmoved run (24.9 against 5.83;
    a consistent restart on the new grid makes it 240 times the acceleration there: the carried
    displacement is not the new grid's equilibrium at its finest scale) that dies down within two frames,
    and the motion stays within 1 % of the peak of the unmoved run's (8.4e-3). (A nudge of 1e-6 moves a
    node of the new grid across the force radius for five of the frame's six substeps, now that the load
    is read at every substep: 1.5e-2, a different load, not the carry.)"""
    runs = []
    for nudge in (0.0, 1e-10):
        scene = _nudged_scene(nudge)
        disp, acc = [], []
        for fr in scene.frames(1, 16):
            disp.append(fr.displacement.copy())
            acc.append(scene._acc.copy())  # the acceleration on the (welded) mesh
            if fr.number == 11:
                assert fr.stats["factorizations"] == (1 if nudge else 0)  # a new grid, or the old one
        runs.append((np.array(disp), np.array(acc)))
    (d0, a0), (d1, a1) = runs
    largest = np.abs(a0).max()
    kick = np.abs(a1[10:]).max(axis=(1, 2)) / largest
    error = np.abs(d1 - d0).max() / np.abs(d0).max()
    print("acceleration after the carry / the unmoved run's largest, frames 11-16:", kick.round(2), "motion error",
          error)
    assert np.abs(a1[:10] - a0[:10]).max() == 0
    assert kick.max() < 5 and kick[2:].max() < 2 and error < 0.01


# ------------------------------------------------------------- rho_inf in
@pytest.mark.parametrize("kwargs, words", [
    ({"rho_inf": 1.5}, "rho_inf=1.5: must be in [0, 1]"),
    ({"rho_inf": -0.1}, "rho_inf=-0.1: must be in [0, 1]"),
    ({"rho_inf": "soft"}, "rho_inf='soft': must be a real number in [0, 1]"),
    ({"rho_inf": True}, "rho_inf=True: must be a real number"),
    ({"scheme": "euler", "rho_inf": 0.5}, "rho_inf=0.5: only scheme='generalized-alpha' takes a rho_inf"),
])
def test_a_bad_rho_inf_is_refused_by_the_scene(kwargs, words):
    v, f = sheet(9, 1.0)
    with pytest.raises(pg.SceneError) as info:
        pg.Scene((v, f), **kwargs)
    assert str(info.value).startswith(words)


def test_rho_inf_reaches_the_grids_and_one_factorization_serves_a_held_load():
    v, f = sheet(21, 1.0)
    force = pg.Force([0, 0, 0], [0, 0, -1], 30.0, 0.2, 0.5)
    scene = pg.Scene((v, f), pg.Material(density=1.0, damping=2.0), [force], resolution=17, rho_inf=0.25)
    frames = list(scene.frames(1, 8))
    steppers = [p.stepper for g in scene._groups.values() for p in g.patches]
    assert [(s.scheme, s.rho_inf) for s in steppers] == [(GA, 0.25)]
    assert sum(fr.stats["factorizations"] for fr in frames) == 1


def _scene_text(extra: str) -> str:
    return textwrap.dedent("""
        mesh = "sheet.obj"
        frames = [1, 3]
        {extra}
        [[force]]
        center = [0, 0, 0]
        direction = [0, 0, -1]
        magnitude = 50.0
        force_radius = 0.3
        deform_radius = 0.7
        [grid]
        resolution = 9
    """).format(extra=extra)


@pytest.mark.parametrize("extra, starts", [
    ("rho_inf = 2.0", "scene.toml: rho_inf=2.0: must be in [0, 1]"),
    ('rho_inf = "a"', "scene.toml: rho_inf: expected a number, got 'a'"),
    ('scheme = "newmark"\nrho_inf = 0.5', "scene.toml: rho_inf=0.5: only scheme='generalized-alpha' takes"),
])
def test_a_scene_file_with_a_bad_rho_inf_exits_2_with_one_line(tmp_path, extra, starts):
    write_sheet(tmp_path / "sheet.obj")
    (tmp_path / "scene.toml").write_text(_scene_text(extra))
    result = proxygrid("run", "scene.toml", "--out", "out", cwd=tmp_path)
    assert_error_line(result, starts)
    assert not (tmp_path / "out").exists()


def test_a_scene_file_and_the_command_line_set_rho_inf(tmp_path):
    write_sheet(tmp_path / "sheet.obj")
    (tmp_path / "scene.toml").write_text(_scene_text("rho_inf = 0.3"))
    scene = pg.load_scene(tmp_path / "scene.toml").scene
    assert (scene.scheme, scene.rho_inf) == (GA, 0.3)
    result = proxygrid("deform", "sheet.obj", "--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50",
                       "--force-radius", "0.3", "--deform-radius", "0.7", "--resolution", "9", "--frames", "1:3",
                       "--rho-inf", "0.3", "--out", "out", "--quiet", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "sheet.0003.obj").is_file()


@pytest.mark.parametrize("args, starts", [
    (["--rho-inf", "1.01"], "--rho-inf=1.01: must be in [0, 1]"),
    (["--rho-inf", "big"], "--rho-inf: expected a number, got 'big'"),
    (["--scheme", "euler", "--rho-inf", "0.5"], "--rho-inf=0.5: only scheme='generalized-alpha' takes"),
])
def test_a_bad_rho_inf_flag_exits_2_with_one_line(tmp_path, args, starts):
    sheet_path = write_sheet(tmp_path / "sheet.obj")
    result = proxygrid("deform", sheet_path, "--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50",
                       "--force-radius", "0.3", "--deform-radius", "0.7", "--resolution", "9", "--frames", "1:3",
                       *args, "--out", tmp_path / "out")
    assert_error_line(result, starts)
    assert not (tmp_path / "out").exists()
