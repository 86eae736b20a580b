"""Written frames carry the input file's own numbering (issue 17): its v lines (unused ones too, which
stay still), its faces as written (quads kept, vt/vn per corner), its UVs; the physics is the welded
triangulated surface's."""

from pathlib import Path

import numpy as np
import pytest

from _assets import lines_of, write_quad_obj, write_quad_ply
from proxygrid import Force, Material, Scene, load_mesh
from proxygrid.cli.main import main

SHARED = Path("..") / "shared" / "meshes"
FRAMES = (1, 5)
FORCE = dict(center=[0.0, 0.0, 0.0], direction=[0.0, 0.0, -1.0], magnitude=50.0, force_radius=0.3,
             deform_radius=0.7)
FLAGS = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50", "--force-radius", "0.3",
         "--deform-radius", "0.7", "--resolution", "9", "--damping", "2"]


def flags_of(force: dict) -> list[str]:
    def value(v):
        return ",".join(map(repr, v)) if isinstance(v, list) else repr(v)

    return [f"--{k.replace('_', '-')}=" + value(v) for k, v in force.items()]


def run_cli(mesh: Path, out: Path, fmt: str, force: dict = FORCE) -> None:
    status = main(["deform", str(mesh), *flags_of(force), "--resolution", "9", "--damping", "2",
                   "--frames", f"{FRAMES[0]}:{FRAMES[1]}", "--out", str(out), "--format", fmt, "-q"])
    assert status == 0


def welded_run(mesh, force: dict = FORCE) -> dict[int, np.ndarray]:
    """The same scene on the welded triangulated surface given as arrays: positions per welded vertex."""
    arrays = load_mesh((mesh.welded_vertices, mesh.welded_faces))
    scene = Scene(arrays, material=Material(damping=2.0), forces=[Force(**force)], resolution=9)
    return {f.number: np.array(f.vertices) for f in scene.frames(*FRAMES)}


def position_to_welded(mesh) -> tuple[np.ndarray, np.ndarray]:
    """For each file position, its welded vertex, and whether no face uses it."""
    out = np.full(len(mesh.layout.positions), -1)
    out[mesh.layout.vertex_of] = mesh.weld_index
    unused = ~np.isin(np.arange(len(out)), mesh.layout.corner_position)
    return np.maximum(out, 0), unused


def spot_force(mesh) -> dict:
    """A push on spot's side, in its own units."""
    side = mesh.welded_vertices[np.argmax(mesh.welded_vertices[:, 0])]
    return dict(center=side.tolist(), direction=[-1.0, 0.0, 0.0], magnitude=20.0, force_radius=0.1,
                deform_radius=0.3)


@pytest.mark.parametrize("which", ["generated", "spot"])
def test_obj_frames_have_the_files_lines_faces_and_unused_vertices(tmp_path, which):
    source = write_quad_obj(tmp_path / "sheet.obj") if which == "generated" else SHARED / "spot.obj"
    mesh = load_mesh(source)
    force = FORCE if which == "generated" else spot_force(mesh)
    run_cli(source, tmp_path / "out", "obj", force)
    reference = welded_run(mesh, force)
    v_in, vt_in, f_in = (lines_of(source, k) for k in ("v", "vt", "f"))
    which_welded, unused = position_to_welded(mesh)
    assert unused.sum() == (1 if which == "generated" else 0)
    moved = 0.0
    for k in range(FRAMES[0], FRAMES[1] + 1):
        path = tmp_path / "out" / f"{source.stem}.{k:04d}.obj"
        v_out, vt_out, f_out = (lines_of(path, kw) for kw in ("v", "vt", "f"))
        assert len(v_out) == len(v_in) and vt_out == vt_in
        assert f_out == f_in  # the faces as written: corner counts, v/vt/vn indices
        positions = load_mesh(path).layout.positions
        np.testing.assert_array_equal(positions[unused], mesh.layout.positions[unused])  # unused: still
        moved = max(moved, float(np.abs(positions - mesh.layout.positions).max()))
        np.testing.assert_allclose(positions[~unused], reference[k][which_welded[~unused]], rtol=0, atol=1e-12)
    assert moved > 1e-3


def test_ply_frames_keep_the_vertex_element_and_quads(tmp_path):
    source = write_quad_ply(tmp_path / "sheet.ply")
    mesh = load_mesh(source)
    run_cli(source, tmp_path / "out", "ply")
    reference = welded_run(mesh)
    which_welded, unused = position_to_welded(mesh)
    assert unused.sum() == 1
    for k in range(FRAMES[0], FRAMES[1] + 1):
        back = load_mesh(tmp_path / "out" / f"sheet.{k:04d}.ply")
        layout = back.layout
        assert len(layout.positions) == len(mesh.layout.positions)
        np.testing.assert_array_equal(layout.sizes, np.full(100, 4))  # quads stay quads
        np.testing.assert_array_equal(layout.corner_position, mesh.layout.corner_position)
        np.testing.assert_array_equal(back.uv, mesh.uv)
        np.testing.assert_array_equal(layout.positions[unused], mesh.layout.positions[unused])
        np.testing.assert_allclose(layout.positions, reference[k][which_welded], rtol=0, atol=1e-12)


def test_save_mesh_writes_an_unused_vertex_back_and_keeps_quads(tmp_path):
    from proxygrid import save_mesh

    source = write_quad_obj(tmp_path / "sheet.obj")
    mesh = load_mesh(source)
    new = mesh.vertices + [0.0, 0.0, 0.25]
    out = save_mesh(tmp_path / "moved.obj", mesh, new)
    assert lines_of(out, "f") == lines_of(source, "f") and len(lines_of(out, "v")) == len(lines_of(source, "v"))
    assert [ln for ln in out.read_text().splitlines() if ln.startswith(("g ", "usemtl", "mtllib", "#"))] == [
        "# an artist's sheet", "mtllib sheet.mtl", "g sheet", "usemtl skin"]
    np.testing.assert_array_equal(load_mesh(out).vertices, new)
    np.testing.assert_array_equal(mesh.file_vertices(new)[60], [5.0, 5.0, 5.0])  # the unused v line
