"""Nothing silent (issue 15): what a deformation cannot do is a ProxygridWarning, listed in the
report / frame stats and counted in the summary, and one line on the command line's stderr."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import proxygrid as pg
from _sheets import sheet, write_sheet

TRIANGLE = np.array([[0, 1, 2]])


def poke(magnitude=1.0, center=(0.0, 0.0, 0.0), force_radius=0.15, deform_radius=0.3):
    return pg.Force(list(center), [0, 0, -1], magnitude, force_radius, deform_radius)


def with_blob(height=0.1, radius=0.05):
    """The sheet with a closed icosphere blob hovering inside the sphere."""
    import trimesh

    v, f = sheet()
    blob = trimesh.creation.icosphere(subdivisions=1, radius=radius)
    return np.vstack([v, blob.vertices + [0.0, 0.0, height]]), np.vstack([f, blob.faces + len(v)])


def with_flake(height=0.2):
    """The sheet with a small open sheet (5 x 5 vertices) hovering wholly inside the sphere."""
    v, f = sheet()
    fv, ff = sheet(5, 0.05)
    return np.vstack([v, fv + [0.0, 0.0, height]]), np.vstack([f, ff + len(v)])


def test_the_warning_is_a_user_warning_and_exported():
    assert issubclass(pg.ProxygridWarning, UserWarning) and "ProxygridWarning" in pg.__all__


def test_a_region_that_catches_no_vertex():
    report = pg.DeformReport()
    with pytest.warns(pg.ProxygridWarning, match=r"^forces\[0\]: its deformation region \(center \(5, 5, 5\), "
                      r"radius 0.3\) catches no vertex of the mesh: nothing moves$") as caught:
        out = pg.deform(sheet(), [poke(center=(5, 5, 5))], report=report)
    assert np.array_equal(out, sheet()[0]) and report.warnings == [str(caught[0].message)]
    assert caught[0].filename == __file__  # points at the user's call


def test_a_closed_piece_inside_the_sphere_follows_the_surface_it_sits_on():
    report = pg.DeformReport()
    mesh = with_blob()
    with pytest.warns(pg.ProxygridWarning, match=r"^forces\[0\]: a closed piece of 42 vertices around \(0, 0, 0.1\) "
                      r"lies wholly inside the sphere: made to follow the surface it sits on \(the piece of \d+ "
                      r"vertices around \(0, 0, 0\), 0.17 R away\)$"):
        out = pg.deform(mesh, [poke()], report=report)
    assert report.warnings == report.followed and report.skipped == [] and report.unmoved == []
    d = out - mesh[0]
    n = len(sheet()[0])
    # the blob rides with the sheet under it: its lowest vertex moves as the sheet's center
    lowest = n + int(np.argmin(mesh[0][n:, 2]))
    assert abs(d[lowest, 2] - d[:n, 2].min()) <= 0.02 * np.abs(d).max()


def test_a_piece_with_no_solved_surface_near_stays_still_and_is_said():
    report = pg.DeformReport()
    mesh = with_blob(height=0.25, radius=0.02)
    with pytest.warns(pg.ProxygridWarning, match=r"forces\[0\]: a closed piece of 42 vertices around \(0, 0, 0.25\) "
                      r"lies wholly inside the sphere: left unmoved \(no solved piece within 0.0\d+\)$"):
        out = pg.deform(mesh, [poke()], report=report)
    n = len(sheet()[0])
    assert np.array_equal(out[n:], mesh[0][n:]) and np.abs(out[:n] - mesh[0][:n]).max() > 0
    assert report.warnings == report.skipped and report.followed == [] and len(report.unmoved) == 1


def test_an_open_sheet_inside_the_sphere_is_not_called_closed():
    report = pg.DeformReport()
    with pytest.warns(pg.ProxygridWarning, match=r"forces\[0\]: an open sheet of 25 vertices around \(0, 0, 0.2\) "
                      "lies wholly inside the sphere with no part outside to hold it: left unmoved"):
        pg.deform(with_flake(), [poke()], report=report)
    assert not any("closed" in w for w in report.warnings)
    with pytest.warns(pg.ProxygridWarning, match="an open sheet of 25 vertices .* made to follow"):
        pg.deform(with_flake(0.02), [poke()])


def test_a_single_triangle_too_small_for_the_stencil():
    sliver = np.array([[0.27, -0.03, 0.0], [0.27, 0.03, 0.0], [2.0, 0.0, 0.0]])
    report = pg.DeformReport()
    with pytest.warns(pg.ProxygridWarning, match=r"forces\[0\]: a piece of 3 vertices around \(0.27, 0, 0\) is too "
                      r"small to solve alone: \d+ active grid nodes, fewer than the 13 .*: left unmoved"):
        out = pg.deform((sliver, TRIANGLE), [poke()], report=report)
    assert np.array_equal(out, sliver) and report.grids == []
    # a triangle wholly inside the sphere is an open sheet
    small = np.array([[0.0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]])
    with pytest.warns(pg.ProxygridWarning, match="an open sheet of 3 vertices"):
        pg.deform((small, TRIANGLE), [poke()])


def test_a_force_radius_beyond_the_deformation_radius():
    wide = poke(force_radius=0.5)
    match = r"forces\[1\]: its force radius 0.5 exceeds its deformation radius 0.3"
    with pytest.warns(pg.ProxygridWarning, match=match):
        pg.deform(sheet(), [poke(center=(0.6, 0.6, 0)), wide])
    with pytest.warns(pg.ProxygridWarning, match=match):  # a constant: said when the scene is made
        pg.Scene(sheet(), forces=[poke(center=(0.6, 0.6, 0)), wide])
    keyed = pg.Force([0, 0, 0], [0, 0, -1], 1.0, {1: 0.1, 4: 0.6}, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", pg.ProxygridWarning)
        scene = pg.Scene(sheet(), pg.Material(damping=5.0), [keyed], resolution=17)
        scene.frame(2)  # force radius 0.267: fine
    with pytest.warns(pg.ProxygridWarning, match=r"forces\[0\]: its force radius 0.433 exceeds") as caught:
        frames = list(scene.frames(3, 6))
    assert len(caught) == 1 and all(len(fr.stats["warnings"]) == 1 for fr in frames)


def test_a_peak_beyond_the_deformation_radius_is_an_unphysical_dent():
    with pytest.warns(pg.ProxygridWarning, match=r"forces\[0\]: the peak displacement \S+ exceeds the deformation "
                      r"radius 0.3 \(\S+ times\) on the grid of the piece of \d+ vertices around \(0, 0, 0\): "
                      "an unphysical dent"):
        pg.deform(sheet(), [poke(magnitude=1e5)], resolution=17)
    scene = pg.Scene(sheet(), pg.Material(damping=5.0), [poke(magnitude=1e6)], resolution=17)
    with pytest.warns(pg.ProxygridWarning, match="unphysical dent") as caught:
        frames = list(scene.frames(1, 6))
    assert len(caught) == 1  # once, although its numbers change from frame to frame
    assert all(any("unphysical dent" in w for w in fr.stats["warnings"]) for fr in frames[1:])


def test_a_scene_warns_once_per_condition_and_every_frame_lists_it():
    scene = pg.Scene(with_blob(), pg.Material(damping=5.0), [poke()], resolution=17)
    with pytest.warns(pg.ProxygridWarning, match="a closed piece") as caught:
        frames = list(scene.frames(1, 8))
    assert len(caught) == 1
    assert frames[0].stats["warnings"] == []  # the rest mesh
    assert all(fr.stats["warnings"] == [str(caught[0].message)] for fr in frames[1:])
    assert list(scene.summary()["warnings"].values()) == [7]
    # a moving force that misses the mesh: one warning, though its center changes every frame
    moving = pg.Force({1: [5, 5, 5], 8: [6, 5, 5]}, [0, 0, -1], 1.0, 0.1, 0.3)
    with pytest.warns(pg.ProxygridWarning, match="catches no vertex") as caught:
        frames = list(pg.Scene(sheet(), forces=[moving], resolution=17).frames(1, 8))
    assert len(caught) == 1 and len({fr.stats["warnings"][0] for fr in frames[1:]}) == 7


def test_no_warning_on_a_clean_poke():
    with warnings.catch_warnings():
        warnings.simplefilter("error", pg.ProxygridWarning)
        report = pg.DeformReport()
        pg.deform(sheet(), [poke()], resolution=17, report=report)
        scene = pg.Scene(sheet(), pg.Material(damping=5.0), [poke()], resolution=17)
        frames = list(scene.frames(1, 4))
        static = scene.static(4)
    assert report.warnings == [] and all(fr.stats["warnings"] == [] for fr in [*frames, static])
    assert scene.summary()["warnings"] == {}


def proxygrid(*args):
    return subprocess.run([sys.executable, "-m", "proxygrid", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("frames", [[], ["--frames", "1:4"]])
def test_the_command_line_says_each_warning_once_on_stderr_and_exits_0(tmp_path, frames):
    mesh = write_sheet(tmp_path / "sheet.obj")
    stats = tmp_path / "stats.json"
    result = proxygrid("deform", mesh, "--center", "5,5,5", "--direction", "0,0,-1", "--magnitude", "50",
                       "--force-radius", "0.3", "--deform-radius", "0.7", "--resolution", "9", *frames,
                       "--out", tmp_path / "out", "--json", stats, "--quiet")  # --quiet does not hide it
    assert result.returncode == 0, result.stderr
    message = "forces[0]: its deformation region (center (5, 5, 5), radius 0.7) catches no vertex of the mesh: " \
              "nothing moves"
    assert result.stderr.splitlines() == [f"proxygrid: warning: {message}"]
    data = json.loads(stats.read_text())
    listed = [f["stats"]["warnings"] for f in data["frames"]]
    assert listed == ([[message]] if not frames else [[], [message], [message], [message]])
    assert list(data["summary"]["warnings"].values()) == [1 if not frames else 3]


def test_the_command_line_says_a_piece_was_made_to_follow(tmp_path):
    v, f = with_blob()
    mesh = tmp_path / "blob.obj"
    mesh.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in v)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    stats = tmp_path / "stats.json"
    result = proxygrid("deform", mesh, "--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "1",
                       "--force-radius", "0.15", "--deform-radius", "0.3", "--resolution", "17",
                       "--out", tmp_path / "out", "--json", stats, "--quiet")
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("proxygrid: warning: forces[0]: a closed piece of 42 vertices")
    assert "made to follow the surface it sits on" in lines[0]
    data = json.loads(stats.read_text())
    assert data["frames"][0]["stats"]["followed"] == [lines[0].removeprefix("proxygrid: warning: ")]
