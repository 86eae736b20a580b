"""The interactive view (issue 18): picking by screen coordinates, placing a force, saving a scene
file that runs; the window itself under a virtual display (Xvfb), started here on a free display
number. CI installs Xvfb (.ci/run); there (CI=true) a missing Xvfb fails the test instead of skipping it."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

import proxygrid as pg
from proxygrid.cli.main import main
from proxygrid.scene.scenefile import read_scene_file

from _display import virtual_display

pytest.importorskip("pyvista")
ROOT = Path(__file__).resolve().parents[1]
SIZE = (640, 480)


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    """A unit icosphere written as OBJ: (path, welded vertices, mean edge length)."""
    ico = trimesh.creation.icosphere(subdivisions=3)
    path = tmp_path_factory.mktemp("ball") / "ball.obj"
    pg.save_mesh(path, pg.load_mesh((ico.vertices, ico.faces), name="ball"), ico.vertices)
    return path, np.asarray(ico.vertices), float(ico.edges_unique_length.mean())


def facing_vertex(vertices, camera_position):
    """The vertex nearest the camera (on a sphere about the origin: the one facing it squarely)."""
    c = np.asarray(camera_position, dtype=float)
    return vertices[np.argmax(vertices @ (c / np.linalg.norm(c)))]


def run_frames(scene_file, out):
    return subprocess.run([sys.executable, "-m", "proxygrid", "run", str(scene_file), "--frames", "1:8", "--out",
                           str(out), "-q"], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                          capture_output=True, text=True, timeout=300)


def test_a_pick_at_the_pixel_of_a_surface_point_returns_it_and_a_saved_scene_runs(tmp_path, ball, capsys):
    from proxygrid.render.view import Viewer

    path, vertices, edge = ball
    viewer = Viewer(path, size=SIZE, off_screen=True)
    try:
        target = facing_vertex(vertices, viewer.plotter.camera_position[0])
        x, y = viewer.display_position(target)
        hit = viewer.pick(round(x), round(y))
        assert np.linalg.norm(hit.point - target) < 0.1 * edge
        assert hit.normal @ target > 0.999  # the sphere's outward normal
        assert viewer.pick(2, 2) is None  # a corner: the background
        force = viewer.click(round(x), round(y)).point
        assert np.linalg.norm(np.asarray(viewer.forces[0].center) - target) < 0.1 * edge
        assert np.asarray(viewer.forces[0].direction) @ target < -0.999  # pushing in
        saved = viewer.save(tmp_path / "picked.toml")
    finally:
        viewer.plotter.close()
    printed = capsys.readouterr().out
    assert "proxygrid view: picked center" in printed and "[[force]]" in printed
    block = printed[printed.index("[[force]]"):]
    assert block.strip() in saved.read_text()  # the printed block is the one saved
    spec = read_scene_file(saved)
    assert np.allclose(spec.forces[0].center, force, atol=1e-5)
    result = run_frames(saved, tmp_path / "frames")
    assert result.returncode == 0, result.stderr
    last = pg.load_mesh(tmp_path / "frames" / "ball.0008.obj").vertices
    assert np.abs(last - pg.load_mesh(path).vertices).max() > 0.01  # the placed force pushes


def test_moving_the_force_of_a_scene_file_keeps_its_settings(tmp_path, ball, capsys):
    from proxygrid.render.view import Viewer

    path, vertices, edge = ball
    scene = tmp_path / "scene.toml"
    scene.write_text(textwrap.dedent(f"""\
        mesh = "{path.as_posix()}"
        frames = [1, 12]
        [material]
        damping = {{1 = 0.0, 12 = 6.0}}
        [[force]]
        center = [1.0, 0.0, 0.0]
        direction = [-1, 0, 0]
        magnitude = {{1 = 0.0, 4 = 300.0}}
        force_radius = 0.1
        deform_radius = 0.4
        [grid]
        resolution = 17
        [render]
        view = "fit"
        """))
    viewer = Viewer(path, scene, size=SIZE, off_screen=True)
    try:
        target = facing_vertex(vertices, viewer.plotter.camera_position[0])
        viewer.click(*(round(c) for c in viewer.display_position(target)))
        (tmp_path / "sub").mkdir()
        saved = viewer.save(tmp_path / "sub" / "moved.toml")  # the paths relative to another folder
        with pytest.raises(pg.ProxygridError, match="is the scene file read"):
            viewer.save(scene)
    finally:
        viewer.plotter.close()
    spec = read_scene_file(saved)
    assert len(spec.forces) == 1 and np.linalg.norm(np.asarray(spec.forces[0].center) - target) < 0.1 * edge
    force = spec.forces[0]
    assert [force.at(k).magnitude for k in (1, 2.5, 4, 9)] == [0.0, 150.0, 300.0, 300.0]  # its keyframes kept
    assert spec.options["resolution"] == 17 and spec.frames == (1, 12)
    assert [spec.material.at(k).coefficients.damping for k in (1, 12)] == [0.0, 6.0]
    assert spec.mesh.resolve() == path.resolve()


def test_no_display_is_one_line(ball, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    if sys.platform in ("darwin", "win32"):
        pytest.skip("a display is assumed on macOS and Windows")
    assert main(["view", str(ball[0])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("proxygrid: error: view: no display") and "Traceback" not in err


def test_bad_view_arguments_are_one_line(tmp_path, ball, capsys):
    assert main(["view", str(tmp_path / "none.obj")]) == 2
    assert "none.obj: no such file" in capsys.readouterr().err
    assert main(["view", str(ball[0]), "--save", str(ball[0])]) == 2
    assert "--save" in capsys.readouterr().err
    (tmp_path / "x.toml").write_text("")
    assert main(["view", str(ball[0]), "--save", str(tmp_path / "x.toml")]) == 2
    assert "exists" in capsys.readouterr().err


@pytest.fixture
def xvfb():
    """A virtual X display (":N") for the test."""
    with virtual_display() as display:
        yield display


#: Run in a subprocess on the virtual display: `proxygrid view MESH --save FILE`, its window's
#: `show` replaced by a script that takes a screenshot and clicks (through the window's own
#: interactor events) on the surface point facing the camera.
WINDOW_SCRIPT = """
import json, sys, time
import numpy as np
import proxygrid.render.view as view
from proxygrid.cli.main import main

def scripted_show(self):
    self.open()
    shot = self.screenshot()
    rest = self.view.surface.rest
    c = np.asarray(self.plotter.camera_position[0])
    target = rest[np.argmax(rest @ (c / np.linalg.norm(c)))]
    x, y = (round(v) for v in self.display_position(target))
    hit = self.pick(x, y)
    iren = self.plotter.iren.interactor
    iren.SetEventInformation(x, y, 0, 0)
    iren.InvokeEvent("LeftButtonPressEvent")
    iren.InvokeEvent("LeftButtonReleaseEvent")
    background = np.abs(shot.astype(int) - 255).sum(axis=2) > 30
    first = self.number
    iren.SetKeySym("Right")
    iren.InvokeEvent("KeyPressEvent")  # the right arrow steps a frame
    stepped = self.number
    self.toggle_play()  # space: play, on the window's timer
    deadline = time.monotonic() + 30
    while self.number <= stepped and time.monotonic() < deadline:
        iren.ProcessEvents()
        time.sleep(0.01)
    self.toggle_play()
    print("RESULT " + json.dumps({"first": first, "stepped": stepped, "played": self.number,
                                  "window": type(self.plotter.ren_win).__name__, "shape": shot.shape,
                                  "foreground": float(background.mean()), "target": target.tolist(),
                                  "point": hit.point.tolist(), "forces": len(self.forces)}))
    self.close()

view.Viewer.show = scripted_show
sys.exit(main(sys.argv[1:]))
"""


def test_the_window_opens_shows_the_mesh_and_a_click_places_a_force(tmp_path, ball, xvfb):
    path, vertices, edge = ball
    saved = tmp_path / "clicked.toml"
    env = {**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(ROOT)}
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    result = subprocess.run([sys.executable, "-c", WINDOW_SCRIPT, "view", str(path), "--save", str(saved),
                             "--size", f"{SIZE[0]}x{SIZE[1]}"], cwd=ROOT, env=env, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines() if line.startswith("RESULT ")]
    got = json.loads(lines[0][len("RESULT "):])
    assert got["window"] != "vtkEGLRenderWindow"  # a window on the display, not an off-screen one
    assert got["shape"] == [SIZE[1], SIZE[0], 3]
    assert got["foreground"] > 0.25  # the screenshot shows the mesh
    assert np.linalg.norm(np.subtract(got["point"], got["target"])) < 0.1 * edge
    assert got["forces"] == 1 and "proxygrid view: picked center" in result.stdout
    assert got["stepped"] == got["first"] + 1 and got["played"] > got["stepped"]  # the keys and the timer
    spec = read_scene_file(saved)  # written on close
    assert np.linalg.norm(np.asarray(spec.forces[0].center) - got["target"]) < 0.1 * edge
    run = run_frames(saved, tmp_path / "frames")
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "frames" / "ball.0008.obj").is_file()
