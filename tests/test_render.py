"""Off-screen renders for real (EGL, no display): pixels, a fixed camera, copied frames, options, CLI."""

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from proxygrid import Force, Material, ProxygridError, Scene
from proxygrid.render.options import RenderOptions

render = pytest.importorskip("proxygrid.render.frames")
PIL = pytest.importorskip("PIL.Image")

W, H = 320, 240
#: A pixel "changed" when its RGB values differ by more than this in sum.
CHANGED = 30
#: Above the sheet, a little in front of it, looking at the origin.
CAMERA = ((0.0, -1.6, 3.2), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
CENTER = np.array([0.35, 0.15, 0.0])
RADIUS = 0.45
PLAIN = {"size": (W, H), "camera": CAMERA, "scalar_bar": False, "frame_label": False}


def plain(**looks):
    """The RenderOptions of PLAIN, and ``looks``."""
    return RenderOptions(**PLAIN, **looks)


def sheet(n=31):
    """A flat n x n lattice sheet in z = 0 on [-1, 1]^2: (vertices, faces)."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return vertices, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def pushed(magnitude=60.0):
    force = Force(center=CENTER, direction=[0, 0, -1], magnitude=magnitude, force_radius=0.15,
                  deform_radius=RADIUS)
    return Scene(sheet(), material=Material(density=1.0, damping=4.0), forces=[force], resolution=17)


def image(path):
    return np.asarray(PIL.open(path).convert("RGB")).astype(int)


def size_of(path):
    with PIL.open(path) as picture:
        return picture.size


def project(point, camera=CAMERA, size=(W, H), view_angle=30.0):
    """Pixel (column, row) of a 3D point seen by a pinhole camera (VTK's vertical view angle)."""
    pos, focal, up = (np.asarray(v, dtype=float) for v in camera)
    f = (focal - pos) / np.linalg.norm(focal - pos)
    right = np.cross(f, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, f)
    rel = np.asarray(point, dtype=float) - pos
    z = rel @ f
    t = math.tan(math.radians(view_angle) / 2)
    return size[0] / 2 + (rel @ right) / z / t * size[1] / 2, size[1] / 2 - (rel @ true_up) / z / t * size[1] / 2


def distances_from(center_px, shape):
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    return np.hypot(cols - center_px[0], rows - center_px[1])


@pytest.fixture(scope="module")
def frames():
    """Frames 1 (rest) and 5 (pushed) of the pushed sheet."""
    scene = pushed()
    held = list(scene.frames(1, 5))
    return scene, [held[0], held[-1]]


def test_an_image_is_not_blank(tmp_path, frames):
    scene, (rest, _) = frames
    # auto camera, bar and label
    summary = render.render_frames([rest], tmp_path, scene=scene, options=RenderOptions(size=(W, H)))
    img = image(summary.files[0])
    assert img.shape == (H, W, 3)
    assert img.std() > 20
    not_background = np.abs(img - 255).sum(axis=2) > CHANGED
    assert not_background.sum() > 0.15 * W * H
    assert summary.rendered == 1 and summary.copied == 0
    umask = os.umask(0)
    os.umask(umask)
    assert summary.files[0].stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_pixels_change_near_the_force_and_not_far_from_it(tmp_path, frames):
    scene, pair = frames
    summary = render.render_frames(pair, tmp_path, scene=scene, options=plain(overlays=()))
    rest, deformed = (image(f) for f in summary.files)
    changed = np.abs(deformed - rest).sum(axis=2) > CHANGED
    center = project(CENTER)
    r_px = np.hypot(*np.subtract(project(CENTER + [RADIUS, 0, 0]), center))
    dist = distances_from(center, changed.shape)
    assert changed.sum() > 0.3 * math.pi * r_px**2, changed.sum()  # the dent is seen
    assert changed[dist > 1.25 * r_px].sum() == 0  # and nothing moves outside the deformation sphere
    assert changed[dist < 0.5 * r_px].mean() > 0.5


def test_the_overlays_show_where_the_force_is(tmp_path, frames):
    scene, (_, deformed) = frames
    off = image(render.render_frames([deformed], tmp_path / "off", scene=scene, options=plain(overlays=())).files[0])
    on = image(render.render_frames([deformed], tmp_path / "on", scene=scene,
                                    options=plain(overlays=("spheres", "arrow"))).files[0])
    diff = np.abs(on - off).sum(axis=2) > CHANGED
    center = project(CENTER)
    r_px = np.hypot(*np.subtract(project(CENTER + [RADIUS, 0, 0]), center))
    dist = distances_from(center, diff.shape)
    assert diff.sum() > 200
    rows, cols = np.nonzero(diff)
    # the drawing is centred on the force and held within its deformation sphere (the arrow a little above)
    assert np.hypot(cols.mean() - center[0], rows.mean() - center[1]) < 0.35 * r_px
    assert diff[dist <= 1.3 * r_px].sum() > 0.95 * diff.sum()
    # the arrow comes from above the surface: pixels straight "above" the center (up the picture) change
    tip_from = project(CENTER + [0, 0, RADIUS + 0.15])
    assert tip_from[1] < center[1]
    column = diff[int(tip_from[1]) : int(center[1]), int(round(center[0])) - 2 : int(round(center[0])) + 3]
    assert column.any(axis=1).mean() > 0.8


def test_the_camera_does_not_move(tmp_path):
    still = Scene(sheet(), forces=[])
    # every frame rendered anew: the pictures are identical, bit for bit
    summary = render.render_frames(still, tmp_path / "a", first=1, last=4,
                                   options=RenderOptions(size=(W, H), frame_label=False), copy_unchanged=False)
    assert summary.rendered == 4
    first = image(summary.files[0])
    assert all(np.array_equal(image(f), first) for f in summary.files[1:])
    # the same scene with copies: the later frames are copies of the first (and counted as such)
    frames = list(still.frames(1, 4))
    summary = render.render_frames(frames, tmp_path / "b", scene=still,
                                   options=RenderOptions(size=(W, H), frame_label=False))
    assert (summary.rendered, summary.copied) == (1, 3)
    assert summary.status == ["rendered", "copied", "copied", "copied"]
    assert [f.stats["render"] for f in frames] == summary.status
    assert all(f.read_bytes() == summary.files[0].read_bytes() for f in summary.files[1:])
    assert np.array_equal(image(summary.files[0]), first)


def test_an_unchanged_frame_is_copied_with_its_own_frame_number(tmp_path):
    held = Scene(sheet(), forces=[Force(center=CENTER, direction=[0, 0, -1], magnitude=0.0, force_radius=0.15,
                                        deform_radius=RADIUS)])
    summary = render.render_frames(held, tmp_path, first=1, last=3, options=RenderOptions(size=(W, H)))
    assert (summary.rendered, summary.copied) == (1, 2)
    a, b = image(summary.files[0]), image(summary.files[1])
    differs = np.abs(a - b).sum(axis=2) > 0
    rows, cols = np.nonzero(differs)
    assert differs.any()  # the frame number
    assert rows.max() < H // 6 and cols.max() < W // 2  # and nothing but the label in the upper left corner


@pytest.mark.parametrize("options, starts", [
    ({"size": (0, 240)}, "size="),
    ({"overlays": ("spheres", "nope")}, "overlays: unknown 'nope'"),
    ({"sphere_style": "solid"}, "sphere_style='solid'"),
    ({"camera": "sideways"}, "camera='sideways'"),
    ({"camera": ((0, 0, 1), (0, 0, 1), (0, 1, 0))}, "camera="),
    ({"camera": ((0, 0, 1), (0, 0, 0), (0, 0, 2))}, "camera="),
    ({"background": "notacolor"}, "background='notacolor'"),
    ({"cmap": "nocmap"}, "cmap='nocmap'"),
    ({"clim": (1.0, 0.0)}, "clim="),
])
def test_bad_options_are_a_clear_error(tmp_path, options, starts):
    still = Scene(sheet(5), forces=[])
    with pytest.raises(ProxygridError) as info:
        render.render_frames(still, tmp_path, first=1, last=1, options=RenderOptions(**options))
    assert str(info.value).startswith(starts), str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_an_existing_image_is_kept_without_overwrite(tmp_path):
    still = Scene(sheet(5), forces=[])
    (tmp_path / "mesh.0002.png").write_bytes(b"keep")
    with pytest.raises(ProxygridError, match="mesh.0002.png: exists"):
        render.render_frames(still, tmp_path, first=1, last=2, name="mesh", options=RenderOptions(size=(64, 48)))
    assert (tmp_path / "mesh.0002.png").read_bytes() == b"keep" and not (tmp_path / "mesh.0001.png").exists()


# ------------------------------------------------------------------------------- kinds of force

LINE_A, LINE_B = np.array([-0.45, -0.1, 0.0]), np.array([0.45, 0.25, 0.0])
LINE_R = 0.3


def line_scene():
    line = Force(LINE_A, [0, 0, -1], 60.0, 0.1, LINE_R, kind="line", end=LINE_B)
    return Scene(sheet(), material=Material(density=1.0, damping=4.0), forces=[line], resolution=17)


def segment_px_distance(a_px, b_px, shape):
    """Pixel distance of every pixel to the projected segment a-b."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    p = np.stack([cols, rows], axis=-1).astype(float)
    a, b = np.asarray(a_px), np.asarray(b_px)
    t = np.clip(((p - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * (b - a)), axis=-1)


@pytest.mark.parametrize("style", ["translucent", "wire"])
def test_a_line_force_is_drawn_as_its_capsules_along_the_segment(tmp_path, style):
    scene = line_scene()
    deformed = list(scene.frames(1, 4))[-1]
    off = image(render.render_frames([deformed], tmp_path / "off", scene=scene, options=plain(overlays=())).files[0])
    on = image(render.render_frames([deformed], tmp_path / "on", scene=scene,
                                    options=plain(overlays=("spheres",), sphere_style=style)).files[0])
    diff = np.abs(on - off).sum(axis=2) > CHANGED
    a_px, b_px = project(LINE_A), project(LINE_B)
    r_px = np.hypot(*np.subtract(project(LINE_A + [LINE_R, 0, 0]), a_px))
    dist = segment_px_distance(a_px, b_px, diff.shape)
    # the drawing hugs the segment: nothing beyond the deformation capsule (a little slack for perspective)
    assert diff.sum() > 500
    assert diff[dist > 1.3 * r_px].sum() <= 0.01 * diff.sum()
    # and covers it from end to end, the caps beyond both ends included
    axis = (LINE_B - LINE_A) / np.linalg.norm(LINE_B - LINE_A)
    spots = [LINE_A + t * (LINE_B - LINE_A) for t in np.linspace(0, 1, 7)]
    spots += [LINE_A - 0.8 * LINE_R * axis, LINE_B + 0.8 * LINE_R * axis]
    window = 0.35 * r_px if style == "translucent" else 0.6 * r_px
    for spot in spots:
        near = distances_from(project(spot), diff.shape) < window
        assert diff[near].mean() > (0.5 if style == "translucent" else 0.05), (spot, diff[near].mean())


def test_a_line_force_arrow_stands_at_the_segment_midpoint(tmp_path):
    scene = line_scene()
    deformed = list(scene.frames(1, 4))[-1]
    off = image(render.render_frames([deformed], tmp_path / "off", scene=scene, options=plain(overlays=())).files[0])
    on = image(render.render_frames([deformed], tmp_path / "on", scene=scene,
                                    options=plain(overlays=("arrow",))).files[0])
    diff = np.abs(on - off).sum(axis=2) > CHANGED
    mid = (LINE_A + LINE_B) / 2
    rows, cols = np.nonzero(diff)
    top, bottom = project(mid + [0, 0, LINE_R + 0.1]), project(mid + [0, 0, 0.1])
    assert diff.sum() > 50
    # every changed pixel is near the vertical through the midpoint, between its ends
    assert np.all(np.abs(cols - (top[0] + bottom[0]) / 2) < 8)
    assert rows.min() >= top[1] - 8 and rows.max() <= bottom[1] + 8


def test_radial_arrows_stand_on_the_normal_out_for_a_push_in_for_a_suck():
    import trimesh
    from proxygrid.render.overlays import Surface, radial_spots
    from proxygrid.pipeline.select import prepared

    ball = trimesh.creation.icosphere(subdivisions=3)
    s = Scene((np.asarray(ball.vertices), np.asarray(ball.faces)), forces=[])
    prep = prepared(s.mesh)
    surface = Surface(prep.vertices, prep.faces, prep.incidence.astype(float), prep.tree)
    normals = surface.normals()
    top = prep.vertices[np.argmax(prep.vertices[:, 2])]
    for magnitude in (1.0, -1.0):
        state = Force(top, None, magnitude, 0.3, 0.6, kind="radial").at(1)
        starts, directions, length = radial_spots(state, surface, prep.vertices, normals)
        assert len(starts) >= 5 and length > 0
        radial = starts / np.linalg.norm(starts, axis=1, keepdims=True)
        # along the surface's normal (the ball's radius), pointing out for a push and in for a suck
        assert np.all(np.sign(magnitude) * np.einsum("ij,ij->i", directions, radial) > 0.98)
        # always outside the surface: a push starts on it, a suck ends on it
        tips = starts + length * directions
        on_surface = starts if magnitude > 0 else tips
        assert np.allclose(np.linalg.norm(on_surface, axis=1), 1.0, atol=1e-6)
        assert np.all(np.linalg.norm(np.vstack([starts, tips]), axis=1) >= 1.0 - 1e-6)
        # around the center, within the force radius
        assert np.all(np.linalg.norm(on_surface - top, axis=1) < 0.3)


def test_radial_arrows_are_drawn_above_the_center(tmp_path):
    radial = Force(CENTER, None, -60.0, 0.15, RADIUS, kind="radial")
    scene = Scene(sheet(), material=Material(density=1.0, damping=4.0), forces=[radial], resolution=17)
    deformed = list(scene.frames(1, 4))[-1]
    off = image(render.render_frames([deformed], tmp_path / "off", scene=scene, options=plain(overlays=())).files[0])
    on = image(render.render_frames([deformed], tmp_path / "on", scene=scene,
                                    options=plain(overlays=("arrow",))).files[0])
    diff = np.abs(on - off).sum(axis=2) > CHANGED
    center = project(CENTER)
    up = project(CENTER + [0, 0, 0.6 * RADIUS])
    rows, cols = np.nonzero(diff)
    assert diff.sum() > 100
    assert rows.min() < center[1] - 0.5 * (center[1] - up[1])  # they stand up from the surface (+z, out)
    assert np.hypot(cols.mean() - center[0], rows.mean() - (center[1] + up[1]) / 2) < 0.5 * (center[1] - up[1])


@pytest.mark.parametrize("kind", ["line", "radial"])
def test_overlays_of_a_moving_force_are_updated_in_place(tmp_path, monkeypatch, kind):
    import pyvista as pv

    moving = {1: [-0.4, 0.0, 0.0], 4: [0.2, 0.0, 0.0]}
    end = {1: [-0.2, 0.2, 0.0], 4: [0.4, 0.2, 0.0]} if kind == "line" else None
    force = Force(moving, None if kind == "radial" else [0, 0, -1], 60.0, 0.1, 0.3, kind=kind, end=end)
    scene = Scene(sheet(), material=Material(density=1.0, damping=4.0), forces=[force], resolution=17)
    added = []
    original = pv.Plotter.add_mesh

    def counting(self, mesh, *args, **kwargs):
        added.append(kwargs.get("name"))
        return original(self, mesh, *args, **kwargs)

    monkeypatch.setattr(pv.Plotter, "add_mesh", counting)
    summary = render.render_frames(scene, tmp_path, first=1, last=4, options=plain())
    assert summary.rendered == 4
    assert len(added) == 4, added  # the mesh; two capsules (or spheres) and the arrow(s), made once


def test_importing_render_loads_no_render_library_and_changes_nothing(tmp_path):
    code = textwrap.dedent(f"""
        import json, os, sys
        import numpy as np
        before = dict(os.environ)
        import proxygrid.render.frames
        heavy = sorted({{m.split(".")[0] for m in sys.modules}} & {{"pyvista", "vtk", "vtkmodules", "imageio"}})
        from proxygrid import Scene
        from proxygrid.render.options import RenderOptions
        v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
        summary = proxygrid.render.frames.render_frames(Scene((v, np.array([[0, 1, 2]])), forces=[]), {str(tmp_path)!r},
                                                 first=1, last=1, options=RenderOptions(size=(32, 24)))
        import pyvista
        print(json.dumps([heavy, dict(os.environ) == before, pyvista.OFF_SCREEN, summary.rendered]))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no display, and no warning about one
    assert json.loads(result.stdout.splitlines()[-1]) == [[], True, False, 1]


# ---------------------------------------------------------------------------------------------- CLI


def write_scene(folder, frames="[1, 4]"):
    vertices, faces = sheet(9)
    lines = [f"v {x} {y} {z}" for x, y, z in vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    (folder / "sheet.obj").write_text("\n".join(lines) + "\n")
    path = folder / "scene.toml"
    path.write_text(textwrap.dedent(f"""
        mesh = "sheet.obj"
        frames = {frames}
        [[force]]
        center = [0, 0, 0]
        direction = [0, 0, -1]
        magnitude = {{1 = 0, 3 = 50}}
        force_radius = 0.3
        deform_radius = 0.7
        [grid]
        resolution = 9
        [render]
        size = [160, 120]
        background = "#203040"
    """))
    return path


def proxygrid(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "proxygrid", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_cli_render_and_movie_end_to_end(tmp_path):
    scene = write_scene(tmp_path, frames="[1, 6]")
    out, movie, stats = tmp_path / "out", tmp_path / "wobble.gif", tmp_path / "stats.json"
    result = proxygrid("run", scene, "--out", out, "--movie", movie, "--json", stats, "--camera", "top",
                       "--overlays", "spheres,arrow,grid")
    assert result.returncode == 0, result.stderr
    # no warning about a display; off a terminal, plain progress lines only
    assert all(": frame " in ln for ln in result.stderr.splitlines()), result.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([f"sheet.000{k}.obj" for k in range(1, 7)] + [f"sheet.000{k}.png" for k in range(1, 7)]
                           + ["sheet.run.json"])
    assert size_of(out / "sheet.0003.png") == (160, 120)  # the file's [render] size
    assert tuple(image(out / "sheet.0001.png")[-1, 0]) == (0x20, 0x30, 0x40)  # and background
    with PIL.open(movie) as gif:
        assert gif.n_frames == 6
    data = json.loads(stats.read_text())
    render_stats = data["summary"]["render"]
    assert render_stats["images"] == 6 and render_stats["rendered"] + render_stats["copied"] == 6
    assert data["summary"]["time"]["render"] > 0
    assert [f["stats"]["render"] for f in data["frames"]].count("copied") == render_stats["copied"]
    assert data["frames"][2]["image"].endswith("sheet.0003.png")
    assert "images 6" in result.stdout and "movie" in result.stdout


def test_cli_render_checks_existing_images_first_and_bad_flags(tmp_path, capsys):
    from proxygrid.cli.main import main

    scene = write_scene(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sheet.0003.png").write_bytes(b"keep")
    result = proxygrid("run", scene, "--out", out, "--render")
    assert result.returncode == 2 and result.stderr.startswith(f"proxygrid: error: {out / 'sheet.0003.png'}: exists")
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0003.png"]  # nothing computed
    for args, starts in [
        (["--movie", tmp_path / "x.avi"], "--movie: "),
        (["--render", "--size", "12by4"], "--size: "),
        (["--render", "--camera", "1,2:3"], "--camera: "),
        (["--render", "--overlays", "arrows"], "--overlays: "),
        (["--render", "--sphere-style", "solid"], "--sphere-style: "),
        (["--render", "--background", "nocolor"], "--background: "),
    ]:
        assert main(["run", str(scene), "--out", str(tmp_path / "o2"), *map(str, args)]) == 2, args
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"proxygrid: error: {starts}"), lines
    assert not (tmp_path / "o2").exists() or not any((tmp_path / "o2").iterdir())


def test_cli_movie_without_imageio_is_one_line_telling_how_to_install(tmp_path):
    scene = write_scene(tmp_path)
    code = textwrap.dedent(f"""
        import sys
        sys.modules["imageio"] = None  # as if the movie extra were not installed
        from proxygrid.cli.main import main
        sys.exit(main(["run", {str(scene)!r}, "--out", {str(tmp_path / "out")!r}, "--movie", "m.gif"]))
    """)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("proxygrid: error: --movie: needs imageio"), lines
    assert 'pip install -e ".[movie]"' in lines[0]
    assert not (tmp_path / "out").exists()


def test_commands_without_rendering_load_no_render_library(tmp_path):
    scene = write_scene(tmp_path)
    code = textwrap.dedent(f"""
        import sys
        from proxygrid.cli.main import main
        assert main(["--help"]) == 0 and main(["run", "--help"]) == 0
        assert main(["run", {str(scene)!r}, "--out", {str(tmp_path / "out")!r}, "--quiet"]) == 0
        heavy = sorted({{m.split(".")[0] for m in sys.modules}} & {{"pyvista", "vtk", "vtkmodules", "imageio"}})
        print(heavy, file=sys.stderr)
    """)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stderr.strip().splitlines()[-1] == "[]"
    assert "--render" in result.stdout and "--movie" in result.stdout


def test_cli_deform_static_renders_one_image_with_an_explicit_camera(tmp_path):
    from proxygrid.cli.main import main

    write_scene(tmp_path)
    out = tmp_path / "out"
    args = ["deform", str(tmp_path / "sheet.obj"), "--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50",
            "--force-radius", "0.3", "--deform-radius", "0.7", "--resolution", "9", "--out", str(out), "--quiet",
            "--render", "--size", "96x64", "--camera", "-0.5,-2,3:0,0,0:0,0,1", "--sphere-style", "translucent"]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == ["sheet.run.json", "sheet.static.obj", "sheet.static.png"]
    assert size_of(out / "sheet.static.png") == (96, 64)
    assert main([*args[:-8], "--frames", "1:2", "--movie", str(tmp_path / "m.mp4"), "--overwrite"]) == 0
    assert (tmp_path / "m.mp4").stat().st_size > 0
    assert main([*args[:-8], "--movie", str(tmp_path / "m.gif"), "--overwrite"]) == 2  # one image, no movie
