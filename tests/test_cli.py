"""The proxygrid command line end to end: `python -m proxygrid ...` in a subprocess."""

import errno
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from proxygrid import load_mesh
from proxygrid.cli.main import main
from proxygrid.registry import DEFAULT_DT

from _sheets import write_sheet

FORCE = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50", "--force-radius", "0.3",
         "--deform-radius", "0.7", "--resolution", "9"]





def proxygrid(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "proxygrid", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def assert_error_line(result, starts):
    """Exit 2, nothing on stdout, one line on stderr: 'proxygrid: error: <file or option>: <problem>'."""
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"proxygrid: error: {starts}"), lines[0]
    return lines[0]


@pytest.fixture
def sheet(tmp_path):
    return write_sheet(tmp_path / "sheet.obj")


@pytest.fixture
def scene(tmp_path, sheet):
    path = tmp_path / "scene.toml"
    path.write_text(textwrap.dedent("""
        mesh = "sheet.obj"
        frames = [1, 4]
        [material]
        damping = 2.0
        [[force]]
        center = [0, 0, 0]
        direction = [0, 0, -1]
        magnitude = {1 = 0, 3 = 50}
        force_radius = 0.3
        deform_radius = 0.7
        [grid]
        resolution = 9
    """))
    return path


def test_help_is_fast_and_loads_no_mesh_or_render_library():
    code = textwrap.dedent("""
        import json, sys, time
        t = time.perf_counter()
        from proxygrid.cli.main import main
        codes = [main(["--help"]), main(["run", "--help"]), main(["deform", "--help"]), main(["demo", "--help"])]
        heavy = sorted({m.split(".")[0] for m in sys.modules} & {"pyvista", "vtk", "vtkmodules", "trimesh", "tqdm"})
        print(json.dumps([codes, heavy, time.perf_counter() - t]), file=sys.stderr)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    codes, heavy, _ = json.loads(out.stderr.splitlines()[-1])
    assert codes == [0, 0, 0, 0] and heavy == []  # fast because nothing heavy loads (seconds: benchmarks)
    assert "usage: proxygrid run" in out.stdout and "--deform-radius" in out.stdout
    assert all(command in out.stdout.split("usage: proxygrid run")[0] for command in ("run", "deform", "demo"))


def test_deform_static_writes_one_file_and_leaves_the_input_alone(tmp_path, sheet):
    before = digest(sheet)
    result = proxygrid("deform", sheet, *FORCE, "--out", tmp_path)  # --out is the mesh's own folder
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no progress bar when stderr is not a terminal
    assert digest(sheet) == before
    out = tmp_path / "sheet.static.obj"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sheet.obj", "sheet.run.json", "sheet.static.obj"]
    moved = load_mesh(out).vertices - load_mesh(sheet).vertices
    assert moved[:, 2].min() < 0 and np.abs(moved[:, :2]).max() < 1e-12
    assert "wrote 1 frame" in result.stdout and "solves 1" in result.stdout


def test_deform_frames_and_run_write_zero_padded_frames(tmp_path, sheet, scene):
    out = tmp_path / "deformed"
    result = proxygrid("deform", sheet, *FORCE, "--frames", "1:3", "--density", "1", "--damping", "5",
                       "--center", "-0.1,0,0", "--out", out)  # a negative vector, and a later flag wins
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0001.obj", "sheet.0002.obj", "sheet.0003.obj",
                                                      "sheet.run.json"]
    first, last = (load_mesh(out / f"sheet.000{k}.obj").vertices for k in (1, 3))
    assert np.array_equal(first, load_mesh(sheet).vertices)  # frame 1 = start_frame: the rest mesh
    assert last[:, 2].min() < 0

    out = tmp_path / "run"
    result = proxygrid("run", scene, "--out", out, "--format", "ply", "--frames", "2:3")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0002.ply", "sheet.0003.ply", "sheet.run.json"]
    assert "wrote 2 frames" in result.stdout


def test_json_holds_every_frame_and_the_summary(tmp_path, scene):
    report = tmp_path / "stats.json"
    result = proxygrid("run", scene, "--out", tmp_path / "out", "--json", report, "--quiet")
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""
    data = json.loads(report.read_text())
    assert [f["number"] for f in data["frames"]] == [1, 2, 3, 4]
    assert data["frames"][0]["file"].endswith("sheet.0001.obj")
    rest, loaded = data["frames"][0]["stats"], data["frames"][-1]["stats"]
    assert rest["solves"] == 0 and rest["skipped"]  # frame 1 is the rest mesh: no solve, and why
    substeps = math.ceil((1 / 24) / DEFAULT_DT - 1e-9)  # the default substep (6 at 24 fps)
    assert loaded["solves"] > 0 and loaded["skipped"] is None and loaded["substeps"] == substeps
    assert set(loaded["time"]) >= {"region", "projection", "grid", "factorization", "solve", "transfer"}
    assert loaded["grids"][0]["shape"] == [9, 9]
    summary = data["summary"]
    assert summary["frames"] == 4
    assert summary["solves"] == sum(f["stats"]["solves"] for f in data["frames"])
    assert sum(summary["skipped"].values()) == sum(f["stats"]["skipped"] is not None for f in data["frames"])
    assert summary["time"]["writing"] > 0 and summary["wall"] > 0


def test_existing_frames_are_kept_without_overwrite(tmp_path, scene):
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    stamps = {p.name: (p.stat().st_mtime_ns, digest(p)) for p in out.iterdir()}
    (out / "sheet.0001.obj").unlink()  # the first missing, a later one there: every path is checked
    result = proxygrid("run", scene, "--out", out)
    line = assert_error_line(result, f"{out / 'sheet.0002.obj'}: exists")
    assert line.endswith("(and 2 more frame files); pass --overwrite to replace")
    assert not (out / "sheet.0001.obj").exists()  # nothing was computed or written
    assert main(["run", str(scene), "--out", str(out), "--overwrite", "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == set(stamps)
    assert all(digest(out / name) == d for name, (_, d) in stamps.items())  # the same frames again
    assert all((out / name).stat().st_mtime_ns != t for name, (t, _) in stamps.items() if name != "sheet.0001.obj")


def test_bad_input_is_one_error_line_without_traceback(tmp_path, sheet):
    bad = tmp_path / "bad.toml"
    bad.write_text('mesh = "sheet.obj"\n[[force]]\nmagnitude = "big"\n')
    assert_error_line(proxygrid("run", bad, "--out", tmp_path), f"{bad}: force[1]: missing center")
    assert_error_line(proxygrid("deform", sheet, *FORCE, "--magnitude", "big", "--out", tmp_path),
                      "--magnitude: expected a number, got 'big'")


def test_bad_files_and_folders_name_the_path(tmp_path, sheet, scene, capsys):
    def error(*args):
        assert main([str(a) for a in args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("proxygrid: error: "), err
        return err[len("proxygrid: error: "):-1]

    missing = tmp_path / "nope.toml"
    assert error("run", missing, "--out", tmp_path) == f"{missing}: no such file"
    assert error("deform", tmp_path / "nope.obj", *FORCE, "--out", tmp_path) == f"{tmp_path / 'nope.obj'}: no such file"
    (tmp_path / "empty.obj").write_text("")
    assert error("deform", tmp_path / "empty.obj", *FORCE, "--out", tmp_path / "o") == \
        f"{(tmp_path / 'empty.obj').resolve()}: the file is empty"
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    assert error("run", scene, "--out", not_a_folder) == f"{not_a_folder}: exists and is not a folder"
    assert error("run", scene, "--out", tmp_path / "o", "--json", tmp_path / "no" / "s.json") == \
        f"{tmp_path / 'no' / 's.json'}: the folder {tmp_path / 'no'} does not exist"
    under_a_file = not_a_folder / "sub"
    assert error("run", scene, "--out", under_a_file) == f"{under_a_file}: cannot write there: Not a directory"
    no_frames = tmp_path / "noframes.toml"
    no_frames.write_text('mesh = "sheet.obj"\n')
    assert error("run", no_frames, "--out", tmp_path / "o").startswith("--frames: ")
    assert error("run", no_frames, "--frames", "1:2").startswith("--out: required")
    assert error("deform", sheet, *FORCE).startswith("--out: required")
    assert error("deform", sheet, *FORCE[2:], "--out", tmp_path).startswith("--center: required")
    assert error().startswith("COMMAND: required")


@pytest.mark.parametrize("args, starts", [
    (["--deform-radius", "-1"], "--deform-radius: must be > 0, got -1"),
    (["--b", "-2"], "--b=-2.0: must be > 0"),
    (["--c", "-9"], "--c=-9.0: must be > -2 sqrt(b d)"),
    (["--fps", "0"], "--fps=0.0: expected a number > 0"),
    (["--resolution", "3"], "--resolution=3: expected an integer >= 5"),
    (["--resolution", "9.5"], "--resolution: expected an integer, got '9.5'"),
    (["--scheme", "rk4"], "--scheme: invalid choice: 'rk4'"),
    (["--u-axis", "1,0"], "--u-axis: expected X,Y,Z (three numbers), got '1,0'"),
    (["--frames", "5:2"], "--frames: the last frame 2 comes before the first 5"),
    (["--frames", "1:2", "--static"], "--static: not allowed with argument --frames"),
    (["--format", "stl"], "--format: invalid choice: 'stl'"),
    (["--nope"], "--nope: unknown option"),
])
def test_bad_options_name_the_flag(tmp_path, sheet, capsys, args, starts):
    assert main(["deform", str(sheet), *FORCE, "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"proxygrid: error: {starts}"), err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_failing_write_is_an_error_line_and_leaves_no_partial_file(tmp_path, sheet, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("proxygrid.io.atomic.os.fsync", full)
    out = tmp_path / "out"
    assert main(["deform", str(sheet), *FORCE, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == f"proxygrid: error: {out / 'sheet.static.obj'}: cannot write: No space left on device\n"
    assert not out.exists()  # nothing was written: no partial file, and no new empty folder


def test_an_interrupted_run_exits_130_and_leaves_only_whole_frames(tmp_path):
    mesh = write_sheet(tmp_path / "sheet.obj", n=25)
    scene = tmp_path / "slow.toml"
    scene.write_text(textwrap.dedent("""
        mesh = "sheet.obj"
        frames = [1, 400]
        dt = 0.0002
        [[force]]
        center = {1 = [-0.5, 0, 0], 400 = [0.5, 0, 0]}
        direction = [0, 0, -1]
        magnitude = 50
        force_radius = 0.3
        deform_radius = 0.6
        [grid]
        resolution = 17
    """))
    out = tmp_path / "out"
    # (a shell that starts pytest in the background may have it ignore SIGINT; the child must not)
    proc = subprocess.Popen([sys.executable, "-m", "proxygrid", "run", str(scene), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not (out / "sheet.0003.obj").exists():
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    names = sorted(p.name for p in out.iterdir())
    assert proc.returncode == 130, (stderr, names)
    said = "\n".join(ln for ln in stderr.splitlines() if ": frame " not in ln)  # but the progress lines
    assert "Traceback" not in stderr and said.startswith("proxygrid: interrupted"), stderr
    assert 3 <= len(names) < 400, names
    assert names == [f"sheet.{k:04d}.obj" for k in range(1, len(names) + 1)], names  # no temporary file
    n = len(load_mesh(mesh).vertices)
    assert all(len(load_mesh(out / name).vertices) == n for name in names)


def test_demo_runs_the_demo_scene(tmp_path):
    out = tmp_path / "demo"
    result = proxygrid("demo", "--out", out, "--frames", "1:2", "--size", "160x90", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    # the demo renders by default: an image next to each frame
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0001.obj", "sheet.0001.png", "sheet.0002.obj",
                                                    "sheet.0002.png", "sheet.run.json"]
    assert f"demo frames are in {out}" in result.stdout
    out = tmp_path / "plain"
    result = proxygrid("demo", "--out", out, "--frames", "1:2", "--no-render", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["sheet.0001.obj", "sheet.0002.obj", "sheet.run.json"]


def test_negative_values_after_flags(tmp_path, sheet, capsys):
    out = tmp_path / "out"
    args = ["deform", str(sheet), *FORCE, "--magnitude", "-50", "--center", "-0.1,0,0", "--u-axis", "-1,0,0"]
    assert main([*args, "--out", str(out), "--json", str(tmp_path / "s.json"), "--quiet"]) == 0
    moved = load_mesh(out / "sheet.static.obj").vertices - load_mesh(sheet).vertices
    assert moved[:, 2].max() > 0  # a negative magnitude pulls
    assert json.loads((tmp_path / "s.json").read_text())["static"] is True


# ---------------------------------------------------------------------------------------------- issue 9

DATA = Path(__file__).resolve().parents[1] / "data"
SPHERE_FREE = ["--center", "0,0,0", "--magnitude", "50", "--force-radius", "0.3", "--deform-radius", "0.7",
               "--resolution", "9"]


def depth(path, rest):
    return -(load_mesh(path).vertices - rest)[:, 2].min()


def test_a_line_force_and_a_radial_force_write_frames(tmp_path, sheet):
    rest = load_mesh(sheet).vertices
    line = proxygrid("deform", sheet, *SPHERE_FREE, "--kind", "line", "--center", "-0.4,0,0", "--end", "0.4,0,0",
                     "--direction", "0,0,-1", "--force-radius", "0.2", "--frames", "1:3", "--out", tmp_path / "line")
    assert line.returncode == 0, line.stderr
    assert sorted(p.name for p in (tmp_path / "line").iterdir()) == [*(f"sheet.000{k}.obj" for k in (1, 2, 3)),
                                                                  "sheet.run.json"]
    moved = load_mesh(tmp_path / "line" / "sheet.0003.obj").vertices - rest
    assert moved[:, 2].min() < 0
    # the capsule around the segment moves, farther along x than a sphere of the same radius would
    along = np.abs(rest[np.linalg.norm(moved, axis=1) > 0, 0]).max()
    assert along > 0.7
    radial = proxygrid("deform", sheet, *SPHERE_FREE, "--kind", "radial", "--magnitude", "-50", "--frames", "1:3",
                       "--out", tmp_path / "radial")
    assert radial.returncode == 0, radial.stderr
    moved = load_mesh(tmp_path / "radial" / "sheet.0003.obj").vertices - rest
    # on a flat sheet wound toward +z, a negative radial force sucks it in along -z, and only along z
    assert moved[:, 2].min() < 0 and np.abs(moved[:, :2]).max() < 1e-12


def test_a_plastic_deform_leaves_a_deeper_dent_than_an_elastic_one(tmp_path, sheet):
    rest = load_mesh(sheet).vertices
    common = ["deform", str(sheet), *FORCE, "--frames", "1:24", "--damping", "20", "--quiet"]
    assert main([*common, "--out", str(tmp_path / "elastic")]) == 0
    assert main([*common, "--yield-limit", "0.01", "--creep", "4", "--out", str(tmp_path / "plastic")]) == 0
    elastic, plastic = (depth(tmp_path / d / "sheet.0024.obj", rest) for d in ("elastic", "plastic"))
    # under the same held load the elastic sheet has settled; the plastic one has crept in beyond it
    assert elastic > 0 and plastic > 2 * elastic, (elastic, plastic)
    assert depth(tmp_path / "plastic" / "sheet.0012.obj", rest) < plastic  # and goes on creeping
    # below the yield, the same run is the elastic one, bit for bit
    assert main([*common, "--yield-limit", "0.9", "--creep", "4", "--out", str(tmp_path / "below")]) == 0
    assert digest(tmp_path / "below" / "sheet.0024.obj") == digest(tmp_path / "elastic" / "sheet.0024.obj")


@pytest.mark.parametrize("args, starts", [
    (["--magnitude", "5"], "--direction: required for a sphere force (only --kind radial"),
    (["--kind", "line", "--end", "1,0,0"], "--direction: required for a line force"),
    (["--kind", "line", "--direction", "0,0,-1"], "--end: required for --kind line"),
    (["--direction", "0,0,-1", "--end", "1,0,0"], "--end: only a line force has an end (pass --kind line"),
    (["--kind", "radial", "--end", "1,0,0"], "--end: only a line force has an end"),
    (["--kind", "cone"], "--kind: invalid choice: 'cone'"),
    (["--kind", "line", "--direction", "0,0,-1", "--end", "1,0"], "--end: expected X,Y,Z (three numbers)"),
    (["--kind", "radial", "--yield-limit", "-1", "--frames", "1:2"], "--yield-limit=-1: must be >= 0"),
    (["--kind", "radial", "--creep", "-2", "--frames", "1:2"], "--creep=-2: must be >= 0"),
    (["--kind", "radial", "--creep", "fast"], "--creep: expected a number, got 'fast'"),
    (["--kind", "radial", "--creep", "2"], "--creep: plastic flow takes time; pass --frames A:B"),
    (["--kind", "line", "--direction", "0,0,-1", "--end", "1,0,0", "--region", "box"],
     "--region: box is the thesis's square around a point; a line force needs --region sphere"),
])
def test_bad_kind_end_and_plasticity_flags_exit_2_with_one_line(tmp_path, sheet, args, starts):
    result = proxygrid("deform", sheet, *SPHERE_FREE, *args, "--out", tmp_path / "out")
    assert_error_line(result, starts)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_the_press_line_example_leaves_a_groove(tmp_path):
    started = time.perf_counter()
    out = tmp_path / "press"
    result = proxygrid("run", DATA / "press-line.toml", "--out", out, "--frames", "1:40", "--quiet")
    assert result.returncode == 0, result.stderr
    seconds = time.perf_counter() - started
    rest = load_mesh(DATA / "sheet.obj").vertices
    pressed = load_mesh(out / "sheet.0020.obj").vertices - rest
    # 16 frames after the release (at frame 32 the converged motion still moves 2.7e-3 of the peak a
    # frame; backward Euler's numerical damping had it still by then)
    last = load_mesh(out / "sheet.0040.obj").vertices - rest
    before = load_mesh(out / "sheet.0039.obj").vertices - rest
    peak, groove = np.linalg.norm(pressed, axis=1).max(), np.linalg.norm(last, axis=1).max()
    print(f"press-line: peak {peak:.4f}, groove {groove:.4f} after the release, {seconds:.2f} s")
    assert groove > 0.2 * peak  # the force is gone and the groove stays
    assert np.abs(last - before).max() < 1e-3 * peak  # settled
    assert -last[:, 2].min() > 100 * max(last[:, 2].max(), 0)  # pressed in
    # along the segment, within the deformation capsule around it
    moved = np.linalg.norm(last, axis=1) > 0
    x, y = rest[moved, 0], rest[moved, 1]
    assert np.all(np.hypot(np.maximum(np.abs(x) - 0.4, 0), y) < 0.35)
