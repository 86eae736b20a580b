"""Pictures a person would choose (issue 18): the model upright and filling the picture, a close-up
of the region, and a dent that shows by its shading alone (``color="none"``). Off-screen renders."""

import math

import numpy as np
import pytest
import trimesh

import proxygrid as pg
from proxygrid.cli.main import main
from proxygrid.render.options import RenderOptions
from proxygrid.scene.scene import Frame

render = pytest.importorskip("proxygrid.render.frames")
PIL = pytest.importorskip("PIL.Image")

W, H = 480, 360
#: A pixel is foreground when its RGB values differ from the white background by more than this in sum.
FOREGROUND = 30


def image(path):
    return np.asarray(PIL.open(path).convert("RGB")).astype(int)


def foreground_box(img, right=1.0, top=0.0):
    """(width, height) of the foreground's bounding box, in pixels, left of ``right`` of the width
    and below ``top`` of the height (the scalar bar and the frame label left out)."""
    fg = np.abs(img - 255).sum(axis=2) > FOREGROUND
    fg[:, int(right * img.shape[1]):] = False
    fg[: int(top * img.shape[0])] = False
    rows, cols = np.nonzero(fg)
    return cols.max() - cols.min() + 1, rows.max() - rows.min() + 1


def capsule(axis):
    """A capsule 2.4 long and 0.6 wide standing along world ``axis`` (1: y, 2: z)."""
    c = trimesh.creation.capsule(height=1.8, radius=0.3, count=[24, 24])  # along z
    v, f = trimesh.remesh.subdivide_to_size(c.vertices, c.faces, max_edge=0.08)
    v = v if axis == 2 else v[:, [0, 2, 1]] * [1, 1, -1]
    return pg.load_mesh((v, f), name=f"capsule-{'yz'[axis - 1]}")


def side_push(mesh, axis):
    """A static push into the capsule's side, at a third of its height, along -x."""
    center = np.zeros(3)
    center[0], center[axis] = 0.3, 0.4
    force = pg.Force(center=center, direction=[-1, 0, 0], magnitude=2.0, force_radius=0.1, deform_radius=0.3)
    return pg.Scene(mesh, forces=[force], resolution=17)


def test_a_tall_model_stands_upright_and_fills_the_picture(tmp_path):
    mesh = capsule(1)
    scene = side_push(mesh, 1)
    summary = render.render_frames(scene, tmp_path, first=1, last=2,
                                   options=RenderOptions(size=(W, H), overlays=(), frame_label=False))
    width, height = foreground_box(image(summary.files[-1]), right=0.78)  # the scalar bar is right of 0.78
    assert height > 2.0 * width, (width, height)  # 2.4 tall, 0.6 wide: upright
    assert height > 0.8 * H  # it fills the picture
    position, focal, up = (np.asarray(x) for x in summary.camera)
    view = (position - focal) / np.linalg.norm(position - focal)
    assert np.cross(up, view) @ [0, 1, 0] == pytest.approx(0.0, abs=1e-12)  # world y is straight up the picture
    assert up @ [0, 1, 0] > 0.9
    assert view[0] > 0.3  # seen from the side it is pushed on (+x)
    assert 15 < math.degrees(math.asin(view[1])) < 50  # from a little above: a three-quarter view


def test_a_model_along_z_stands_upright_with_up_z_from_the_command_line(tmp_path, capsys):
    mesh = capsule(2)
    path = tmp_path / "capsule.obj"
    pg.save_mesh(path, mesh, mesh.vertices)
    status = main(["deform", str(path), "--center", "0.3,0,0.4", "--direction=-1,0,0", "--magnitude", "2",
                   "--force-radius", "0.1", "--deform-radius", "0.3", "--resolution", "17", "--out",
                   str(tmp_path / "out"), "--render", "--up", "z", "--no-overlays", "--size", f"{W}x{H}", "-q"])
    assert status == 0, capsys.readouterr().err
    width, height = foreground_box(image(tmp_path / "out" / "capsule.static.png"), right=0.78, top=0.1)
    assert height > 2.0 * width, (width, height)
    assert max(width / W, height / H) >= 0.35
    # and lying down when told that y is up: wider than tall
    status = main(["deform", str(path), "--center", "0.3,0,0.4", "--direction=-1,0,0", "--magnitude", "2",
                   "--force-radius", "0.1", "--deform-radius", "0.3", "--resolution", "17", "--out",
                   str(tmp_path / "lying"), "--render", "--up", "y", "--no-overlays", "--size", f"{W}x{H}", "-q"])
    assert status == 0
    width, height = foreground_box(image(tmp_path / "lying" / "capsule.static.png"), right=0.78, top=0.1)
    assert width > 1.5 * height, (width, height)


def test_a_bad_up_axis_is_one_line(tmp_path, capsys):
    status = main(["deform", "x.obj", "--center", "0,0,0", "--direction", "0,0,1", "--magnitude", "1",
                   "--force-radius", "0.1", "--deform-radius", "0.3", "--out", str(tmp_path), "--render",
                   "--up", "w"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "--up" in err and "Traceback" not in err


def test_the_region_view_is_a_close_up_of_the_deformation_sphere(tmp_path):
    mesh = capsule(1)
    scene = side_push(mesh, 1)
    fit = render.render_frames(scene, tmp_path / "fit", first=1, last=2, options=RenderOptions(size=(W, H)))
    close = render.render_frames(scene, tmp_path / "region", first=1, last=2,
                                 options=RenderOptions(size=(W, H), view="region"))
    (p_fit, f_fit, _), (p_close, f_close, _) = (np.asarray(s.camera) for s in (fit, close))
    assert np.allclose((p_fit - f_fit) / np.linalg.norm(p_fit - f_fit),
                       (p_close - f_close) / np.linalg.norm(p_close - f_close))  # the same side
    assert np.linalg.norm(p_close - f_close) < 0.5 * np.linalg.norm(p_fit - f_fit)
    assert np.linalg.norm(f_close - [0.3, 0.4, 0]) < 0.3  # looking at the region (its radius 0.3)


def project(points, camera, size, window_center=(0.0, 0.0)):
    """Pixel (column, row) of 3D points seen by a pinhole camera with VTK's 30 degree view angle."""
    pos, focal, up = (np.asarray(v, dtype=float) for v in camera)
    f = (focal - pos) / np.linalg.norm(focal - pos)
    right = np.cross(f, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, f)
    rel = np.atleast_2d(points) - pos
    z = rel @ f
    t = math.tan(math.radians(15.0))
    col = size[0] / 2 + (rel @ right) / z / t * size[1] / 2 + window_center[0] * size[0] / 2
    row = size[1] / 2 - (rel @ true_up) / z / t * size[1] / 2
    return np.column_stack([col, row])


def test_a_dent_of_a_fifth_of_the_radius_shows_with_no_color_map(tmp_path):
    ico = trimesh.creation.icosphere(subdivisions=5)
    mesh = pg.load_mesh((ico.vertices, ico.faces), name="sphere")
    center, radius = np.array([0.0, 0.0, 1.0]), 0.5

    def force(m):
        return pg.Force(center, [0, 0, -1], m, radius / 3, radius)

    unit = np.abs(pg.deform(mesh, [force(1.0)]) - mesh.vertices).max()
    push = force(0.2 * radius / unit)  # the static peak is a fifth of the deformation radius
    d = pg.deform(mesh, [push]) - mesh.vertices
    assert np.abs(d).max() == pytest.approx(0.2 * radius, rel=1e-6)
    frames = [Frame(1, mesh.vertices, np.zeros_like(d), {}), Frame(2, mesh.vertices + d, d, {})]
    summary = render.render_frames(frames, tmp_path, scene=pg.Scene(mesh, forces=[push]), copy_unchanged=False,
                                   options=RenderOptions(size=(W, H), color="none", overlays=(), frame_label=False))
    rest, dented = (image(p).mean(axis=2) for p in summary.files)
    diff = np.abs(dented - rest)
    # the dent's disc: the rest vertices inside the deformation sphere that face the camera
    position = np.asarray(summary.camera[0])
    v = mesh.welded_vertices
    facing = (v * (position - v)).sum(axis=1) > 0  # the unit sphere's normal is the vertex itself
    inside = np.linalg.norm(v - center, axis=1) < radius
    px = project(v[facing & inside], summary.camera, (W, H))
    rows, cols = np.mgrid[:H, :W]
    from scipy.spatial import cKDTree

    near = cKDTree(px).query(np.column_stack([cols.ravel(), rows.ravel()]))[0].reshape(H, W)
    disc = near < 2.0
    beyond = project(v[facing & (np.linalg.norm(v - center, axis=1) > 1.25 * radius)], summary.camera, (W, H))
    far = cKDTree(beyond).query(np.column_stack([cols.ravel(), rows.ravel()]))[0].reshape(H, W) < 2.0
    far &= ~(near < 8.0)
    assert disc.sum() > 0.02 * W * H and far.sum() > 0.1 * W * H
    assert diff[disc].mean() > 8.0, diff[disc].mean()  # gray levels: the dent shows by its shading
    assert np.percentile(diff[disc], 90) > 20.0
    assert diff[far].mean() < 0.5 and diff[far].max() <= 3  # and nothing changes elsewhere


def test_the_up_axis_and_the_turned_named_views():
    from proxygrid.render.camera import model_up, up_rotation

    # the common test models are y up: spot is about as deep along z as tall, the teapot 1.27 times
    for name in ("spot", "teapot", "suzanne", "stanford-bunny"):
        assert np.array_equal(model_up(pg.load_mesh(f"../shared/meshes/{name}.obj").welded_vertices), [0, 1, 0])
    tall_z = np.array([[0, 0, 0], [0.5, 0.6, 2.0]])
    assert np.array_equal(model_up(tall_z), [0, 0, 1])
    assert np.array_equal(model_up(tall_z, "-x"), [-1, 0, 0])
    sheet = np.array([[-1, -1, 0], [1, 1, 0.1]])  # a flat sheet lies flat, whichever its thin axis
    assert np.array_equal(model_up(sheet), [0, 0, 1]) and np.array_equal(model_up(sheet[:, [0, 2, 1]]), [0, 1, 0])
    for axis in range(3):
        for sign in (1.0, -1.0):
            up = sign * np.eye(3)[axis]
            turn = up_rotation(up)
            assert np.allclose(turn @ [0, 1, 0], up) and np.allclose(turn.T @ turn, np.eye(3))
            assert np.linalg.det(turn) == pytest.approx(1.0)


def test_the_auto_camera_moves_to_a_view_from_which_the_force_is_not_hidden():
    from proxygrid.render.camera import camera_position, occluded, view_candidates

    target = np.array([[0.0, 0.0, 0.0]])
    push = [np.array([-1.0, 0.0, 0.0])]  # pushed along -x: the camera's first choice is on +x
    first = view_candidates(push, np.array([0.0, 1.0, 0.0]))[0]
    # a wall across that line of sight, a little in front of the target
    c = 0.5 * first
    a, b = np.cross(first, [0, 1, 0]), np.array([0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    corners = [c - 0.3 * a - 0.3 * b, c + 0.3 * a - 0.3 * b, c + 0.3 * a + 0.3 * b, c - 0.3 * a + 0.3 * b]
    wall = np.array([[corners[0], corners[1], corners[2]], [corners[0], corners[2], corners[3]]])
    assert occluded(target, first, wall, 1e-6).all()
    points = np.vstack([wall.reshape(-1, 3), target])
    position, focal, _ = (np.asarray(x) for x in camera_position(points, "auto", (W, H), directions=push,
                                                                 targets=target, triangles=wall))
    view = (position - focal) / np.linalg.norm(position - focal)
    assert not occluded(target, view, wall, 1e-6).any()
    assert view @ first < 0.999  # it moved
    unblocked = camera_position(points, "auto", (W, H), directions=push)  # without the test: the first choice
    assert np.allclose(np.subtract(unblocked[0], unblocked[1]) / np.linalg.norm(np.subtract(unblocked[0],
                                                                                            unblocked[1])), first)


def test_the_render_benchmark_runs(capsys):
    from benchmarks import render_speed

    render_speed.main(["--frames", "3", "--size", "160x120", "--repeat", "1", "--warm-up"])
    out = capsys.readouterr().out
    assert "first image" in out and "later frames" in out


def test_the_scene_file_and_the_flags_set_the_up_axis_the_view_and_the_color(tmp_path):
    from proxygrid.cli.render import glue_axis_values
    from proxygrid.scene.scenefile import read_scene_file

    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")

    def spec(text):
        path = tmp_path / "s.toml"
        path.write_text('mesh = "m.obj"\n[render]\n' + text + "\n")
        return read_scene_file(path).render

    assert spec('up = "z"\nview = "region"\ncolor = "none"') == {"up": "z", "view": "region", "color": "none"}
    assert spec('up = "-X"') == {"up": "-x"}
    assert spec('view = "top"') == {"camera": "top"}  # a camera name, as before
    explicit = spec("position = [0, 0, 3]\nfocal_point = [0, 0, 0]\nup = [0, 1, 0]")
    assert explicit["camera"] == ((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)) and "up" not in explicit
    for text, message in (('up = "w"', "render.up: expected one of x, y, z, -x, -y, -z"),
                          ('color = "red"', "render.color: expected one of displacement, none"),
                          ("up = [0, 0, 1]", "render.position: missing")):
        with pytest.raises(pg.SceneError, match=message.replace("[", r"\[")):
            spec(text)
    assert glue_axis_values(["run", "a.toml", "--up", "-z", "--render"]) == ["run", "a.toml", "--up=-z", "--render"]
    with pytest.raises(pg.ProxygridError, match="up='q'"):
        RenderOptions(up="q").checked()
