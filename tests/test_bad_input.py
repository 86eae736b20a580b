"""Bad input end to end, through the API and the command line.

Every bad mesh, scene file or output gives one line naming the file or field and the problem (exit 2
from the CLI, no traceback), leaves the input byte for byte as it was and leaves no partial frame or
temporary file behind. Meshes that are valid but awkward (degenerate, duplicate or non-manifold faces,
one triangle, a region of zero area, a force far from everything) are handled, never crash: the piece
that cannot move is reported and left unmoved.
"""

import errno
import hashlib
import os
import resource
import signal
import struct
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import proxygrid as pg
from proxygrid.io import obj as obj_file

from _reported import said_once, warned_as_reported
from proxygrid.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
FORCE = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50", "--force-radius", "0.3",
         "--deform-radius", "0.7", "--resolution", "9"]


def sheet_arrays(n=9):
    """A flat n x n lattice in z = 0 on [-1, 1]^2."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return v, np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def obj_text(v, f):
    return "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v.tolist()) + \
        "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f.tolist())


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def leftovers(folder):
    """Names in the output folder that are not whole frames: temporary or hidden files."""
    folder = Path(folder)
    if not folder.exists():
        return []
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") or p.suffix == ".tmp")


def cli(capsys, *args):
    """Run the CLI in-process; return (status, the one error line without its prefix)."""
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    if status == 0:
        return status, captured.err
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("proxygrid: error: "), lines[0]
    assert "Traceback" not in captured.err
    return status, lines[0][len("proxygrid: error: "):]


# ----------------------------------------------------------------------------------------------
# bad mesh files: OBJ, ASCII PLY, binary PLY


def _variants(tmp):
    """{name: (bytes, expected words)} built from one good sheet in each format."""
    v, f = sheet_arrays()
    good = pg.load_mesh((v, f), name="sheet")
    obj = obj_text(v, f)
    pg.save_mesh(tmp / "good.ply", good, encoding="binary")
    pg.save_mesh(tmp / "good_ascii.ply", good, encoding="ascii")
    binary = (tmp / "good.ply").read_bytes()
    ascii_ = (tmp / "good_ascii.ply").read_text()
    (tmp / "good.ply").unlink()
    (tmp / "good_ascii.ply").unlink()
    body = binary.index(b"end_header\n") + len(b"end_header\n")
    head, data = ascii_.split("end_header\n")

    def patched(raw, offset, packed):
        out = bytearray(raw)
        out[offset:offset + len(packed)] = packed
        return bytes(out)

    first = obj.index("\n") + 1
    return {
        "truncated_mid_face.obj": (obj[: obj.rindex("f ") + 5], "a face needs 3"),
        "truncated_mid_vertex.obj": (obj[: obj.index("v ", 200) + 6], "'v' needs 3 numbers"),
        "index_out_of_range.obj": (obj + "f 1 2 999\n", "refers to vertex 999, but the file has 81 vertices"),
        "text_for_number.obj": ("v -1.0 abc 0.0\n" + obj[first:], "'abc' is not a number"),
        "text_for_index.obj": (obj + "f 1 x 3\n", "'x' is not an index"),
        "nan.obj": ("v nan -1.0 0.0\n" + obj[first:], "non-finite value 'nan'"),
        "inf.obj": ("v -1.0 inf 0.0\n" + obj[first:], "non-finite value 'inf'"),
        "truncated_ascii.ply": (ascii_[: len(ascii_) * 2 // 3], "the PLY is truncated"),
        "truncated_last_line_ascii.ply": (ascii_.rstrip("\n")[:-3], "says it has 3 entries but lists 2"),
        "fewer_vertices_declared_ascii.ply": (ascii_.replace("element vertex 81", "element vertex 80"),
                                              "1 data lines more than its header declares"),
        "more_faces_declared_ascii.ply": (ascii_.replace("element face 128", "element face 129"),
                                          "the PLY is truncated"),
        "index_out_of_range_ascii.ply": (ascii_.rstrip("\n").rsplit("\n", 1)[0] + "\n3 0 1 500\n",
                                         "refers to vertex 500, but the file has 81 vertices"),
        "text_for_number_ascii.ply": (ascii_.replace("\n3 0 ", "\n3 zero ", 1), "'zero' is not a number"),
        "nan_ascii.ply": (head + "end_header\nnan" + data[data.index(" "):], "vertex 0 is not finite"),
        "truncated_binary.ply": (binary[: int(len(binary) * 0.6)], "the binary PLY is truncated"),
        "truncated_header_binary.ply": (binary[: body - 20], "the PLY header is incomplete"),
        "extra_bytes_binary.ply": (binary + b"\0" * 5, "face data does not match its header"),
        "more_vertices_declared_binary.ply": (binary.replace(b"element vertex 81", b"element vertex 82"),
                                              "the binary PLY is truncated"),
        "fewer_faces_declared_binary.ply": (binary.replace(b"element face 128", b"element face 127"),
                                            "face data does not match its header"),
        "text_for_count_binary.ply": (binary.replace(b"element face 128", b"element face many"),
                                      "bad PLY header line 'element face many'"),
        "index_out_of_range_binary.ply": (patched(binary, len(binary) - 4, struct.pack("<i", 10**6)),
                                          "refers to vertex 1000000, but the file has 81 vertices"),
        "negative_index_binary.ply": (patched(binary, len(binary) - 4, struct.pack("<i", -5)),
                                      "refers to vertex -5"),
        "nan_binary.ply": (patched(binary, body, struct.pack("<d", float("nan"))), "vertex 0 is not finite"),
        "inf_binary.ply": (patched(binary, body + 8, struct.pack("<d", float("inf"))), "vertex 0 is not finite"),
    }


def _names():
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return sorted(_variants(Path(tmp)))


BAD_MESHES = _names()


@pytest.fixture
def bad_mesh(tmp_path, request):
    content, words = _variants(tmp_path)[request.param]
    path = tmp_path / request.param
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path, words


@pytest.mark.parametrize("bad_mesh", BAD_MESHES, indirect=True)
def test_a_bad_mesh_is_one_line_naming_the_file_and_the_problem(bad_mesh, tmp_path, capsys):
    path, words = bad_mesh
    before = digest(path)
    force = pg.Force(center=[0, 0, 0], direction=[0, 0, -1], magnitude=50, force_radius=0.3, deform_radius=0.7)
    for call in (lambda: pg.load_mesh(path), lambda: pg.deform(path, [force]),
                 lambda: pg.Scene(path, forces=[force])):
        with pytest.raises(pg.MeshError) as info:
            call()
        message = str(info.value)
        assert "\n" not in message and path.name in message and words in message, message
    out = tmp_path / "out"
    status, line = cli(capsys, "deform", path, *FORCE, "--out", out, "--quiet")
    assert status == 2 and path.name in line and words in line, line
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.replace("sheet.obj", path.name))
    status, line = cli(capsys, "run", scene, "--out", out, "--quiet")
    assert status == 2 and path.name in line and words in line, line
    assert digest(path) == before
    assert not out.exists()  # a failed run leaves no new folder behind


# ----------------------------------------------------------------------------------------------
# awkward but valid meshes: handled, reported, never a crash


SCENE = textwrap.dedent("""
    mesh = "sheet.obj"
    frames = [1, 3]
    [material]
    damping = 2.0
    [[force]]
    center = [0, 0, 0]
    direction = [0, 0, -1]
    magnitude = 50
    force_radius = 0.3
    deform_radius = 0.7
    [grid]
    resolution = 9
""")


def awkward_meshes():
    v, f = sheet_arrays()
    mid = 40  # the center vertex
    around = f[np.any(f == mid, axis=1)]
    fin_v = np.vstack([v, [[0.0, 0.0, 0.5]]])
    alone = "lies wholly inside the sphere with no part outside to hold it: left unmoved"
    # name: (vertices, faces, what the report says (None: nothing), whether the sheet still moves)
    return {
        # (mid, mid, 41) is degenerate; (30, 40, 50) is collinear and lies on two diagonals of the
        # sheet, making them non-manifold: closed slivers whose every vertex is one of the solved
        # sheet's, so they move with it and there is nothing to say
        "degenerate faces": (v, np.vstack([f, [[mid, mid, 41]], [[30, 40, 50]]]), None, True),
        # repeats of a face count once (the mesh's welded faces); a face and its reverse are both kept,
        # which makes their edges non-manifold: the reversed copies are slivers of the sheet's vertices
        "duplicate faces": (v, np.vstack([f, around, np.roll(around, 1, axis=1)]), None, True),
        "reversed duplicate faces": (v, np.vstack([f, around[:, ::-1]]), None, True),
        "non-manifold edge (a fin)": (fin_v, np.vstack([f, [[around[0, 0], around[0, 1], 81]]]), None, True),
        "one triangle": (np.array([[0.0, 0, 0], [0.2, 0, 0], [0, 0.2, 0]]), np.array([[0, 1, 2]]), alone, False),
        # the region's only face is a segment (the mesh goes on far away)
        "zero area region": (np.array([[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [5, 5, 5], [5, 6, 5], [6, 5, 5]]),
                             np.array([[0, 1, 2], [3, 4, 5]]), "expected a patch of positive area", False),
    }


@pytest.mark.parametrize("name", list(awkward_meshes()))
def test_awkward_meshes_deform_or_report_the_piece_left_unmoved(name, tmp_path, capsys):
    v, f, reported, moves = awkward_meshes()[name]
    force = pg.Force(center=[0, 0, 0], direction=[0, 0, -1], magnitude=50, force_radius=0.3, deform_radius=0.7)
    report = pg.DeformReport()
    with warned_as_reported(report):  # each condition warned once per call
        out = pg.deform((v, f), [force], resolution=9, report=report)
    assert set(report.warnings) == set(report.skipped) | set(report.followed)  # every piece said
    assert np.isfinite(out).all()
    far = np.linalg.norm(v, axis=1) >= 0.7
    assert np.array_equal(out[far], v[far])  # nothing outside the sphere moves
    if reported:
        assert any(reported in s for s in report.skipped), report.skipped
    else:
        assert report.skipped == []
    assert (np.abs(out - v).max() > 0) == moves
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frames = list(pg.Scene((v, f), forces=[force], resolution=9, material=pg.Material(damping=2.0)).frames(1, 3))
    assert sorted(str(w.message) for w in caught) == sorted(said_once(report.warnings))  # the same, once a scene
    assert all(np.isfinite(fr.vertices).all() and np.array_equal(fr.vertices[far], v[far]) for fr in frames)
    # and through the command line: exit 0, whole frames
    mesh = tmp_path / "sheet.obj"
    mesh.write_text(obj_text(v, f))
    before = digest(mesh)
    status, _ = cli(capsys, "deform", mesh, *FORCE, "--frames", "1:3", "--out", tmp_path / "out", "--quiet")
    assert status == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [*(f"sheet.{k:04d}.obj" for k in (1, 2, 3)),
                                                                 "sheet.run.json"]
    assert digest(mesh) == before


def test_a_force_far_from_everything_moves_nothing(tmp_path, capsys):
    v, f = sheet_arrays()
    force = pg.Force(center=[1e3, 0, 0], direction=[0, 0, -1], magnitude=1e9, force_radius=0.3, deform_radius=0.7)
    caught = r"^forces\[0\]: its deformation region \(center \(1e\+03, 0, 0\), radius 0.7\) catches no vertex"
    with pytest.warns(pg.ProxygridWarning, match=caught):
        assert np.array_equal(pg.deform((v, f), [force]), v)
    with pytest.warns(pg.ProxygridWarning, match=caught):
        frames = list(pg.Scene((v, f), forces=[force]).frames(1, 4))
    assert all(np.array_equal(fr.vertices, v) for fr in frames)
    assert all(fr.stats["solves"] == 0 for fr in frames)
    mesh = tmp_path / "sheet.obj"
    mesh.write_text(obj_text(v, f))
    status, _ = cli(capsys, "deform", mesh, *FORCE, "--center", "1000,0,0", "--out", tmp_path / "out", "--quiet")
    assert status == 0
    assert np.array_equal(pg.load_mesh(tmp_path / "out" / "sheet.static.obj").vertices, v)


@pytest.mark.parametrize("coords", [[0.0, np.nan, 0.0], [np.inf, 0.0, 0.0]])
def test_nan_or_inf_coordinates_in_memory_name_the_vertex(coords):
    v, f = sheet_arrays()
    v[5] = coords
    with pytest.raises(pg.MeshError, match="vertex 5 is not finite"):
        pg.deform((v, f), [pg.Force(center=[0, 0, 0], direction=[0, 0, -1], magnitude=1, force_radius=0.3,
                                    deform_radius=0.7)])


# ----------------------------------------------------------------------------------------------
# keyframes and scene files


@pytest.mark.parametrize("kwargs, words", [
    ({"magnitude": {5: 1.0, 2: 3.0}}, "force.magnitude: keyframes must be in increasing frame order"),
    ({"magnitude": {1: "big"}}, "force.magnitude at frame 1: expected a number, got 'big'"),
    ({"magnitude": {"soon": 1.0}}, "force.magnitude: keyframe 'soon' is not a frame number"),
    ({"magnitude": {}}, "force.magnitude: keyframes are empty"),
    ({"magnitude": [1.0, 2.0]}, "force.magnitude: expected a number, got [1.0, 2.0]"),
    ({"center": {1: [0, 0]}}, "force.center at frame 1: expected a 3-vector"),
    ({"center": {1: "here"}}, "force.center at frame 1: expected a 3-vector"),
    ({"deform_radius": {1: 0.7, 2: float("nan")}}, "force.deform_radius at frame 2: must be finite"),
])
def test_bad_keyframes_name_the_field(kwargs, words):
    values = dict(center=[0, 0, 0], direction=[0, 0, -1], magnitude=1.0, force_radius=0.3, deform_radius=0.7)
    with pytest.raises(pg.SceneError) as info:
        pg.Force(**{**values, **kwargs})
    assert str(info.value).startswith(words), info.value


@pytest.mark.parametrize("kwargs, words", [
    ({"b": {3: 1.0, 1: 2.0}}, "material.b: keyframes must be in increasing frame order"),
    ({"damping": {1: None}}, "material.damping at frame 1: expected a number, got None"),
    ({"c": {1: 2.0, 10: -5.0}}, "material at frame 10: c=-5.0: must be > -2 sqrt(b d)"),
])
def test_bad_material_keyframes_name_the_field(kwargs, words):
    with pytest.raises(pg.SceneError) as info:
        pg.Material(**kwargs)
    assert str(info.value).startswith(words), info.value


@pytest.mark.parametrize("edit, words", [
    (("frames = [1, 3]", "frames = [1, 3"), "line 4, column 1: unclosed array"),
    (("[grid]", "[grid]\nresoluton = 9"), "grid.resoluton: unknown key; did you mean 'resolution'?"),
    (("frames =", "frams ="), "frams: unknown key; did you mean 'frames'?"),
    (("magnitude = 50", "magnitud = 50"), "force[1].magnitud: unknown key; did you mean 'magnitude'?"),
    (("magnitude = 50", 'magnitude = "big"'), "force[1].magnitude: expected a number, got 'big'"),
    (("frames = [1, 3]", 'frames = "1:3"'), "frames: expected [first, last], got '1:3'"),
    (("damping = 2.0", "damping = [2.0]"), "material.damping: expected a number"),
    (("magnitude = 50", "magnitude = {5 = 1.0, 2 = 3.0}"),
     "force[1].magnitude: keyframes must be in increasing frame order"),
    (("magnitude = 50", 'magnitude = {1 = "x"}'), "force[1].magnitude at frame 1: expected a number, got 'x'"),
    (("magnitude = 50", 'magnitude = {"abc" = 1.0}'), "force[1].magnitude: keyframe 'abc' is not a frame number"),
    (("center = [0, 0, 0]", "center = {1 = [0, 0], 3 = [0, 0, 0]}"), "force[1].center at frame 1: expected a 3-vector"),
])
def test_bad_scene_files_are_one_line_naming_the_file_and_key(tmp_path, capsys, edit, words):
    (tmp_path / "sheet.obj").write_text(obj_text(*sheet_arrays()))
    scene = tmp_path / "scene.toml"
    old, new = edit
    assert old in SCENE
    scene.write_text(SCENE.replace(old, new, 1))
    before = digest(scene), digest(tmp_path / "sheet.obj")
    with pytest.raises(pg.ProxygridError) as info:
        pg.load_scene(scene)
    assert str(info.value) == f"{scene}: {words}" or str(info.value).startswith(f"{scene}: {words}"), info.value
    status, line = cli(capsys, "run", scene, "--out", tmp_path / "out", "--quiet")
    assert status == 2 and line.startswith(f"{scene}: {words}"), line
    assert (digest(scene), digest(tmp_path / "sheet.obj")) == before
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------------
# outputs that cannot be written, a disk that fills up mid-run


@pytest.fixture
def sheet(tmp_path):
    path = tmp_path / "sheet.obj"
    path.write_text(obj_text(*sheet_arrays()))
    return path


def test_an_output_folder_that_cannot_be_written(tmp_path, sheet, capsys):
    before = digest(sheet)
    if os.geteuid() == 0:  # root writes through permissions; sysfs refuses new folders even to root
        out = Path("/sys/proxygrid-out")
        try:
            out.mkdir()
        except OSError:
            pass
        else:
            out.rmdir()
            pytest.skip("no folder here that root cannot write")
        expected = f"{out}: cannot write there: "
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        out = locked / "out"
        expected = f"{out}: cannot write there: Permission denied"
    status, line = cli(capsys, "deform", sheet, *FORCE, "--out", out, "--quiet")
    assert status == 2 and line.startswith(expected), line
    assert not out.exists()
    assert digest(sheet) == before


def test_the_disk_filling_up_on_the_third_frame_leaves_two_whole_frames(tmp_path, sheet, capsys, monkeypatch):
    calls = []
    write_obj = obj_file.write_obj

    def filling(fh, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            fh.write(b"v 0.1 0.2")  # half a frame, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return write_obj(fh, *args, **kwargs)

    monkeypatch.setattr(obj_file, "write_obj", filling)
    out = tmp_path / "out"
    before = digest(sheet)
    status, line = cli(capsys, "deform", sheet, *FORCE, "--frames", "1:5", "--out", out,
                       "--json", tmp_path / "stats.json", "--quiet")
    assert status == 2
    assert line == f"{out / 'sheet.0003.obj'}: cannot write: No space left on device"
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0001.obj", "sheet.0002.obj"]
    assert leftovers(out) == []
    n = len(pg.load_mesh(sheet).vertices)
    assert all(len(pg.load_mesh(out / name).vertices) == n for name in ("sheet.0001.obj", "sheet.0002.obj"))
    assert not (tmp_path / "stats.json").exists()
    assert digest(sheet) == before


def _limit_file_size(limit):
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_a_file_size_limit_mid_run_in_a_real_process(tmp_path, sheet, capsys):
    """RLIMIT_FSIZE between the rest frame's size and a deformed frame's (longer numbers): frame 1 is
    written, frame 2 fails part way with EFBIG; one line, exit 2, no traceback, no partial frame."""
    probe = tmp_path / "probe"
    assert main(["deform", str(sheet), *FORCE, "--frames", "1:2", "--out", str(probe), "--quiet"]) == 0
    rest, moved = ((probe / f"sheet.000{k}.obj").stat().st_size for k in (1, 2))
    assert moved > rest + 100
    out = tmp_path / "out"
    before = digest(sheet)
    result = subprocess.run(
        [sys.executable, "-m", "proxygrid", "deform", str(sheet), *FORCE, "--frames", "1:4", "--out", str(out),
         "--quiet"],
        capture_output=True, text=True, timeout=120, cwd=ROOT, preexec_fn=_limit_file_size((rest + moved) // 2))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [f"proxygrid: error: {out / 'sheet.0002.obj'}: cannot write: File too large"]
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0001.obj"]
    assert digest(sheet) == before


@pytest.mark.parametrize("case", ["bad obj", "bad binary ply", "bad toml"])
def test_bad_input_in_a_real_process_has_no_traceback(tmp_path, case):
    if case == "bad obj":
        target = tmp_path / "sheet.obj"
        target.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
        args = ["deform", target, *FORCE, "--out", tmp_path / "out"]
    elif case == "bad binary ply":
        v, f = sheet_arrays()
        target = pg.save_mesh(tmp_path / "sheet.ply", pg.load_mesh((v, f)), encoding="binary")
        target.write_bytes(target.read_bytes()[:-7])
        args = ["deform", target, *FORCE, "--out", tmp_path / "out"]
    else:
        (tmp_path / "sheet.obj").write_text(obj_text(*sheet_arrays()))
        target = tmp_path / "scene.toml"
        target.write_text(SCENE.replace("[grid]", "[grid]\nresoluton = 9"))
        args = ["run", target, "--out", tmp_path / "out"]
    before = digest(target)
    result = subprocess.run([sys.executable, "-m", "proxygrid", *map(str, args)], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"proxygrid: error: {target}"), result.stderr
    assert digest(target) == before
    out = tmp_path / "out"
    assert not out.exists()  # a run that fails before writing leaves no new folder behind
