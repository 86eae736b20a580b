"""TOML scene files: parsing, keyframes, paths, and an error message for every kind of mistake."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from proxygrid import Force, Material, SceneError, load_mesh, load_scene
from proxygrid.registry import DEFAULT_DT, DEFAULT_RHO_INF, DEFAULT_SCHEME
from proxygrid.scene.scenefile import Output, read_scene_file

from _sheets import write_sheet

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"





FORCE = """
[[force]]
center = [0.0, 0.0, 0.0]
direction = [0.0, 0.0, -1.0]
magnitude = 10.0
force_radius = 0.2
deform_radius = 0.6
"""


@pytest.fixture
def scene_dir(tmp_path):
    write_sheet(tmp_path / "sheet.obj")
    return tmp_path


def scene_file(folder, text, name="scene.toml"):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(path):
    with pytest.raises(SceneError) as info:
        read_scene_file(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message[len(f"{path}: "):]


def test_a_full_scene_file_reads_every_key(scene_dir):
    path = scene_file(scene_dir, """
        mesh = "sheet.obj"
        frames = [1, 48]
        fps = 30
        dt = 0.005
        start_frame = 2
        scheme = "newmark"

        [material]
        b = 2.0
        c = {1 = 4.0, "24" = 6.0}
        density = 0.5
        damping = {1 = 0.0, 24 = 5.0}
        su0 = 0.1

        [[force]]
        center = {1 = [-0.5, 0, 0], 48 = [0.5, 0, 0]}
        direction = [0, 0, -1]
        magnitude = {1 = 0.0, 12 = 200.0, 40 = 200.0, 44 = 0.0}
        force_radius = 0.15
        deform_radius = {1 = 0.4, "12.5" = 0.5}

        [[force]]
        center = [0.7, 0.7, 0]
        direction = {1 = [0, 0, -1], 10 = [0, 1, -1]}
        magnitude = -3
        force_radius = 0.1
        deform_radius = 0.2

        [grid]
        resolution = 25
        spacing = 0.05
        projection = "planar"
        region = "box"
        u_axis = [1, 1, 0]

        [output]
        dir = "frames"
        format = "ply"
    """)
    spec = read_scene_file(path)
    assert spec.mesh == scene_dir / "sheet.obj"
    assert spec.frames == (1, 48)
    assert spec.options == {"fps": 30, "dt": 0.005, "start_frame": 2, "scheme": "newmark", "resolution": 25,
                            "spacing": 0.05, "projection": "planar", "region": "box", "u_axis": [1, 1, 0]}
    assert spec.output == Output(scene_dir / "frames", "ply")
    m = spec.material
    assert isinstance(m, Material)
    assert m.tracks["b"].at(7) == 2.0 and m.tracks["d"].at(7) == 1.0  # unset fields keep the default
    assert m.tracks["c"].at(1) == 4.0 and m.tracks["c"].at(24) == 6.0 and m.tracks["c"].at(12.5) == 5.0
    assert m.tracks["damping"].at(100) == 5.0  # held after the last key
    first, second = spec.forces
    assert isinstance(first, Force)
    assert first.at(24.5).center == pytest.approx([0.0, 0, 0])
    assert first.at(1).magnitude == 0.0 and first.at(30).magnitude == 200.0 and first.at(42).magnitude == 100.0
    assert first.at(12.5).deform_radius == 0.5
    assert second.at(10).direction == pytest.approx([0, 1 / np.sqrt(2), -1 / np.sqrt(2)])
    assert second.at(1).magnitude == -3.0


def test_defaults_when_the_file_sets_only_the_mesh(scene_dir):
    spec = read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n'))
    assert spec.frames is None and spec.options == {} and spec.forces == []
    assert spec.output == Output(None, "obj")
    assert spec.material.tracks["b"].at(1) == 1.0


def test_a_single_force_table_is_one_force(scene_dir):
    spec = read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + FORCE.replace("[[force]]", "[force]")))
    assert len(spec.forces) == 1


def test_paths_are_relative_to_the_scene_file_not_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "scenes").mkdir()
    write_sheet(tmp_path / "meshes" / "sheet.obj")
    path = scene_file(tmp_path / "scenes", 'mesh = "../meshes/sheet.obj"\n[output]\ndir = "out"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = read_scene_file(Path("..") / "scenes" / "scene.toml")
    assert spec.mesh.resolve() == (tmp_path / "meshes" / "sheet.obj").resolve()
    assert spec.output.dir.resolve() == (tmp_path / "scenes" / "out").resolve()
    # an absolute path stays as it is
    absolute = scene_file(tmp_path / "scenes", f'mesh = "{(tmp_path / "meshes" / "sheet.obj").as_posix()}"\n', "a.toml")
    assert read_scene_file(absolute).mesh == tmp_path / "meshes" / "sheet.obj"
    assert path.exists()


def test_load_scene_builds_the_scene(scene_dir):
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\nframes = [1, 3]\nfps = 12\n[grid]\nresolution = 9\n' + FORCE)
    sf = load_scene(path)
    assert sf.frames == (1, 3) and sf.path == path
    assert sf.scene.mesh.name == "sheet" and len(sf.scene.mesh.vertices) == 81
    assert sf.scene.fps == 12
    frames = list(sf.scene.frames(1, 3))
    assert [f.number for f in frames] == [1, 2, 3]
    assert np.abs(frames[0].displacement).max() == 0 and np.abs(frames[-1].displacement).max() > 0


def test_syntax_errors_name_the_file_and_line(scene_dir):
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\nfps = = 24\n')
    assert error_of(path) == "line 2, column 7: invalid value"
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\nframes = [1, 48\n')  # arrays may go on: the end says
    assert error_of(path) == "line 3 (the end of the file): unclosed array"
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\n\n[grid\n')
    assert error_of(path).startswith("line 3, column")
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\nfps = 24\nfps = 30\n')
    assert error_of(path).startswith("line 3, column")


@pytest.mark.parametrize("text, expected", [
    ('fsp = 24', "fsp: unknown key; did you mean 'fps'?"),
    ('frame = [1, 2]', "frame: unknown key; did you mean 'frames'?"),
    ('resolution = 33', "resolution: unknown key here; it belongs in [grid]"),
    ('resoltion = 33', "resoltion: unknown key; did you mean 'resolution' in [grid]?"),
    ('[grid]\nresoluton = 33', "grid.resoluton: unknown key; did you mean 'resolution'?"),
    ('[grid]\nfps = 24', "grid.fps: unknown key here; it belongs at the top level"),
    ('[material]\ndensty = 1', "material.densty: unknown key; did you mean 'density'?"),
    ('[output]\nfromat = "ply"', "output.fromat: unknown key; did you mean 'format'?"),
    (FORCE + 'centre = [0, 0, 0]', "force[1].centre: unknown key; did you mean 'center'?"),
    (FORCE + FORCE + 'radius = 1', "force[2].radius: unknown key; did you mean 'force_radius'?"),
    ('zzz = 1', "zzz: unknown key; expected one of mesh, frames, fps, dt, start_frame, scheme, rho_inf, "
                "max_substeps, material, force, grid, output, render, sweep"),
])
def test_unknown_keys_name_the_nearest_valid_key(scene_dir, text, expected):
    assert error_of(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + text + "\n")) == expected


@pytest.mark.parametrize("text, expected", [
    (FORCE.replace("10.0", '"big"'), "force[1].magnitude: expected a number, got 'big'"),
    (FORCE.replace("10.0", "true"), "force[1].magnitude: expected a number, got a boolean"),
    (FORCE.replace("10.0", "nan"), "force[1].magnitude: must be finite, got nan"),
    (FORCE.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]"), "force[1].center: expected a 3-vector [x, y, z], got 2 values"),
    (FORCE.replace("[0.0, 0.0, 0.0]", '[0.0, "a", 0.0]'), "force[1].center[1]: expected a number, got 'a'"),
    (FORCE.replace("[0.0, 0.0, 0.0]", "1.0"), "force[1].center: expected a 3-vector [x, y, z], got 1.0"),
    (FORCE.replace("10.0", "{1 = 0, 5 = 'x'}"), "force[1].magnitude at frame 5: expected a number, got 'x'"),
    (FORCE.replace("10.0", "{a = 1}"), "force[1].magnitude: keyframe 'a' is not a frame number"),
    (FORCE.replace("10.0", "{5 = 1, 2 = 3}"), "force[1].magnitude: keyframes must be in increasing frame order, "
                                              "got 5, 2"),
    (FORCE.replace("10.0", "{}"), "force[1].magnitude: keyframes are empty"),
    (FORCE.replace("10.0", "{1.5 = 2}"), "force[1].magnitude: keyframe '1' holds a table; quote fractional frames: "
                                         '"1.5" = ...'),
    (FORCE.replace("deform_radius = 0.6", "deform_radius = -1"), "force[1].deform_radius: must be > 0, got -1"),
    (FORCE.replace("[0.0, 0.0, -1.0]", "[0, 0, 0]"), "force[1].direction: must not be the zero vector"),
    (FORCE.replace("magnitude = 10.0\n", ""), "force[1]: missing magnitude"),
    ("force = 3", "force: expected [[force]] tables, got 3"),
    ("[material]\nb = -1.0", "material: b=-1.0: must be > 0 (stiffness along u)"),
    ("[material]\ndamping = [1, 2]", "material.damping: expected a number, got an array"),
    ("frames = 48", "frames: expected [first, last], got 48"),
    ("frames = [1, 2, 3]", "frames: expected [first, last], got 3 values"),
    ("frames = [1.0, 48]", "frames[0]: expected an integer, got 1.0 (write 1)"),
    ("frames = [48, 1]", "frames: the last frame 1 comes before the first 48"),
    ("frames = [-2, 1]", "frames: frame numbers name the output files and must be >= 0, got -2"),
    ("fps = '24'", "fps: expected a number, got '24'"),
    ("start_frame = 1.5", "start_frame: expected an integer, got 1.5"),
    ("scheme = 1", "scheme: expected a string, got 1"),
    ("grid = 3", "grid: expected a table [grid], got 3"),
    ("[grid]\nresolution = 33.0", "grid.resolution: expected an integer, got 33.0 (write 33)"),
    ("[grid]\nu_axis = [1, 0]", "grid.u_axis: expected a 3-vector [x, y, z], got 2 values"),
    ('[output]\nformat = "stl"', "output.format: expected one of obj, ply, usd, pc2, got 'stl'"),
    ("[output]\ndir = 3", "output.dir: expected a string, got 3"),
])
def test_wrong_types_and_values_name_the_field(scene_dir, text, expected):
    assert error_of(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + text + "\n")) == expected


def test_the_mesh_must_be_named_and_exist(scene_dir):
    assert error_of(scene_file(scene_dir, "fps = 24\n")).startswith("mesh: missing")
    assert error_of(scene_file(scene_dir, "mesh = 3\n")) == "mesh: expected a string, got 3"
    assert error_of(scene_file(scene_dir, 'mesh = "nope.obj"\n')) == f"mesh: no such file: {scene_dir / 'nope.obj'}"
    assert error_of(scene_file(scene_dir, 'mesh = "."\n')).startswith("mesh: is a directory")


def test_unreadable_scene_files(scene_dir):
    assert error_of(scene_dir / "missing.toml") == "no such file"
    assert error_of(scene_dir) == "is a directory, not a scene file"
    bad = scene_dir / "latin1.toml"
    bad.write_bytes(b'mesh = "sheet.obj"\n# caf\xe9\n')
    assert error_of(bad) == "line 2: not UTF-8 text"


def test_scene_errors_start_with_the_file_name(scene_dir):
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\n[grid]\nresolution = 3\n')
    with pytest.raises(SceneError, match=r"^.*scene\.toml: grid\.resolution=3: expected an integer >= 5"):
        load_scene(path)
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\nscheme = "rk4"\n')
    with pytest.raises(SceneError, match=r"^.*scene\.toml: scheme='rk4': expected one of"):
        load_scene(path)
    (scene_dir / "empty.obj").write_text("")
    path = scene_file(scene_dir, 'mesh = "empty.obj"\n')
    with pytest.raises(SceneError, match=r"scene\.toml: .*empty\.obj: the file is empty$"):
        load_scene(path)


def test_the_demo_scene_reads():
    spec = read_scene_file(DATA / "demo.toml")
    assert spec.mesh == DATA / "sheet.obj" and spec.frames == (1, 60)
    assert spec.output.dir is None  # the demo's frames go where the command line says
    assert spec.forces[0].at(1).magnitude == 0 and spec.forces[0].at(20).magnitude > 0
    assert spec.forces[0].at(40).magnitude == 0
    # the demo runs on the defaults, written out
    assert spec.options["scheme"] == DEFAULT_SCHEME and spec.options["rho_inf"] == DEFAULT_RHO_INF
    assert spec.options["dt"] == pytest.approx(DEFAULT_DT, rel=1e-15)


def test_make_demo_reproduces_the_committed_mesh(tmp_path):
    out = tmp_path / "sheet.obj"
    subprocess.run([sys.executable, str(DATA / "make_demo.py"), "--out", str(out)], check=True, capture_output=True)
    assert out.read_bytes() == (DATA / "sheet.obj").read_bytes()
    made, committed = load_mesh(out), load_mesh(DATA / "sheet.obj")
    assert np.array_equal(made.faces, committed.faces)
    np.testing.assert_allclose(made.vertices, committed.vertices, rtol=0, atol=1e-12)
    np.testing.assert_allclose(made.uv, committed.uv, rtol=0, atol=1e-12)
    assert 5000 <= len(committed.faces) <= 20000 and (DATA / "sheet.obj").stat().st_size < 1.5e6


def test_the_readme_example_reads(scene_dir):
    """The README's scene-file example and the full reference in docs/formats.md (the first ```toml
    block of each one's "## Scene files")."""
    for page in ("README.md", "docs/formats.md"):
        text = (ROOT / page).read_text()
        section = text[text.index("## Scene files"):]
        example = section[section.index("```toml") + len("```toml"):section.index("```", section.index("```toml") + 7)]
        spec = read_scene_file(scene_file(scene_dir, example))
        assert spec.frames == (1, 48) and len(spec.forces) == 1 and spec.options["resolution"] == 33, page
        assert spec.output == Output(scene_dir / "frames", "obj"), page


def test_the_render_table_reads_every_key(scene_dir):
    path = scene_file(scene_dir, """
        mesh = "sheet.obj"
        [render]
        position = [0, -2, 3]
        focal_point = [0, 0, 0]
        up = [0, 1, 0]
        size = [640, 360]
        background = "black"
        cmap = "viridis"
        clim = [0, 0.2]
        overlays = ["spheres", "grid"]
        sphere_style = "translucent"
        smooth_shading = false
        show_edges = true
        scalar_bar = false
        frame_label = false
        anti_aliasing = true
    """)
    render = read_scene_file(path).render
    assert render == {
        "camera": ((0.0, -2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)), "size": (640, 360), "background": "black",
        "cmap": "viridis", "clim": (0.0, 0.2), "overlays": ("spheres", "grid"), "sphere_style": "translucent",
        "smooth_shading": False, "show_edges": True, "scalar_bar": False, "frame_label": False, "anti_aliasing": True,
    }
    assert read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n[render]\nview = "top"\n')).render == \
        {"camera": "top"}
    assert read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n')).render == {}


@pytest.mark.parametrize("text, expected", [
    ("[render]\nsise = [1, 2]", "render.sise: unknown key; did you mean 'size'?"),
    ("[render]\nfocal = [0, 0, 0]", "render.focal: unknown key; did you mean 'focal_point'?"),
    ("[render]\nview = 'sideways'", "render.view: expected one of fit, region, auto, iso, front, back, right, left, "
                                    "top, bottom, got 'sideways'"),
    ("[render]\nview = 'top'\nposition = [0, 0, 1]", "render.position: set either view or position, focal_point "
                                                     "and up, not both"),
    ("[render]\nposition = [0, 0, 1]", "render.focal_point: missing: an explicit camera needs position, "
                                       "focal_point and up"),
    ("[render]\nposition = [0, 0, 1]\nfocal_point = [0, 0, 0]\nup = [0, 0, 1]",
     "render.position: the up vector is along the line of sight"),
    ("[render]\nsize = [640]", "render.size: expected [width, height], got an array"),
    ("[render]\nsize = [640, 0]", "render.size: expected two positive integers (width, height)"),
    ("[render]\noverlays = ['sphere']", "render.overlays: unknown overlay 'sphere'; did you mean 'spheres'?"),
    ("[render]\noverlays = 'arrow'", "render.overlays: expected a list such as [\"spheres\", \"arrow\"], got 'arrow'"),
    ("[render]\nsphere_style = 'solid'", "render.sphere_style: expected one of wire, translucent, got 'solid'"),
    ("[render]\nscalar_bar = 1", "render.scalar_bar: expected true or false, got 1"),
    ("[render]\nclim = [1, 0]", "render.clim: expected [low, high] with low < high, got [1, 0]"),
    ("view = 'top'", "view: unknown key here; it belongs in [render]"),
])
def test_render_table_errors_name_the_key(scene_dir, text, expected):
    assert error_of(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + text + "\n")) == expected


# ---------------------------------------------------------------------------------------------- issue 9

LINE = """
[[force]]
kind = "line"
center = [-0.3, 0.0, 0.0]
end = {1 = [0.3, 0.0, 0.0], 10 = [0.3, 0.2, 0.0]}
direction = [0.0, 0.0, -1.0]
magnitude = 10.0
force_radius = 0.1
deform_radius = 0.4
"""
RADIAL = """
[[force]]
kind = "radial"
center = [0.0, 0.0, 0.0]
magnitude = -5.0
force_radius = 0.2
deform_radius = 0.6
"""


def test_kinds_of_force_and_plasticity_read(scene_dir):
    path = scene_file(scene_dir, 'mesh = "sheet.obj"\n' + FORCE + LINE + RADIAL + textwrap.dedent("""
        [material]
        yield_limit = 0.05
        creep = {1 = 0.0, 10 = 4.0}
    """))
    spec = read_scene_file(path)
    sphere, line, radial = spec.forces
    assert (sphere.kind, line.kind, radial.kind) == ("sphere", "line", "radial")
    assert sphere.end is None and radial.end is None
    np.testing.assert_allclose(line.at(1).end, [0.3, 0.0, 0.0])
    np.testing.assert_allclose(line.at(5.5).end, [0.3, 0.1, 0.0])
    assert radial.at(1).magnitude == -5.0  # no direction needed: it follows the surface's normal
    state = spec.material.at(5.5)
    assert state.yield_limit == 0.05 and state.creep == pytest.approx(2.0)
    # the scene builds and the line force moves the sheet
    frames = list(load_scene(path).scene.frames(1, 3))
    assert np.abs(frames[-1].displacement).max() > 0


def test_a_radial_force_may_give_a_direction(scene_dir):
    text = RADIAL.replace('kind = "radial"', 'kind = "radial"\ndirection = [0, 0, 1]')
    assert read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + text)).forces[0].kind == "radial"


@pytest.mark.parametrize("text, expected", [
    (FORCE + 'kind = "cone"', "force[1].kind: expected one of sphere, line, radial, got 'cone'"),
    (FORCE + "kind = 1", "force[1].kind: expected a string, got 1"),
    (FORCE + "knid = 'line'", "force[1].knid: unknown key; did you mean 'kind'?"),
    (FORCE + "end = [1, 0, 0]", "force[1].end: only a line force has an end (this force's kind is 'sphere'); "
                                'set kind = "line"'),
    (RADIAL + "end = [1, 0, 0]", "force[1].end: only a line force has an end (this force's kind is 'radial'); "
                                 'set kind = "line"'),
    (LINE.replace("end = {1 = [0.3, 0.0, 0.0], 10 = [0.3, 0.2, 0.0]}\n", ""),
     "force[1].end: missing: a line force needs its second point, end = [x, y, z]"),
    (LINE.replace("{1 = [0.3, 0.0, 0.0], 10 = [0.3, 0.2, 0.0]}", "[0.3, 0.0]"),
     "force[1].end: expected a 3-vector [x, y, z], got 2 values"),
    (LINE.replace("[0.3, 0.2, 0.0]}", "'x'}"), "force[1].end at frame 10: expected a 3-vector [x, y, z], got 'x'"),
    (FORCE + LINE.replace("direction = [0.0, 0.0, -1.0]\n", ""), "force[2]: missing direction"),
    (RADIAL.replace("magnitude = -5.0\n", ""), "force[1]: missing magnitude"),
    ("[material]\nyield_limit = -0.1", "material: yield_limit=-0.1: must be >= 0"),
    ("[material]\ncreep = 'fast'", "material.creep: expected a number, got 'fast'"),
    ("[material]\ncreep = {1 = 1.0, 10 = -1.0}", "material at frame 10: creep=-1: must be >= 0"),
    ("[material]\ncrep = 1.0", "material.crep: unknown key; did you mean 'creep'?"),
    ("[material]\nyield = 0.1", "material.yield: unknown key; did you mean 'yield_limit'?"),
    ("creep = 1.0", "creep: unknown key here; it belongs in [material]"),
    ("[grid]\nkind = 'line'", "grid.kind: unknown key here; it belongs in [[force]]"),
    (FORCE + LINE + "[grid]\nregion = 'box'", "grid.region: 'box' is the thesis's square around a point; force[2] is "
                                             'a line force and needs region = "sphere"'),
])
def test_kind_end_and_plasticity_errors_name_the_field(scene_dir, text, expected):
    assert error_of(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + text + "\n")) == expected


def test_the_press_line_example_reads():
    spec = read_scene_file(DATA / "press-line.toml")
    assert spec.mesh == DATA / "sheet.obj"
    (press,) = spec.forces
    assert press.kind == "line" and press.at(1).magnitude == 0
    assert spec.material.at(1).creep > 0 and spec.material.at(1).yield_limit > 0


def test_the_readme_line_and_radial_example_reads(scene_dir):
    """The line-and-radial example: the second ```toml block of docs/formats.md's "## Scene files"."""
    formats = (ROOT / "docs" / "formats.md").read_text()
    start = formats.index("\n## Scene files\n")
    section = formats[start:formats.index("\n## ", start + 1)]
    example = section.split("```toml")[2].split("```")[0]
    spec = read_scene_file(scene_file(scene_dir, 'mesh = "sheet.obj"\n' + example))
    assert [f.kind for f in spec.forces] == ["line", "radial"]
    np.testing.assert_allclose(spec.forces[0].at(12.5).end, [0.4, 0.15, 0.0])
