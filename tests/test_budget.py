"""Inputs that would exhaust memory or time: refused or warned up front (proxygrid.budget, issue 21)."""

import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest

import proxygrid as pg
from proxygrid import budget
from proxygrid.cli.main import main
from solver import footprint

ROOT = Path(__file__).resolve().parents[1]
SHEET = ROOT / "data" / "sheet.obj"
FORCE = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "100", "--force-radius", "0.15",
         "--deform-radius", "0.45"]

# Runs the CLI (or the API) with RLIMIT_AS set to the address space in use plus HEADROOM MiB, after
# everything is imported: prints the exit status (or the error's type and message) last.
CHILD = textwrap.dedent("""
    import json, resource, sys
    import proxygrid as pg
    from proxygrid.cli.main import main
    mode, headroom, args = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
    used = next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmSize:"))
    limit = used + headroom * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))
    if mode == "cli":
        print("status", main(args))
    else:
        force = pg.Force([0, 0, 0], [0, 0, -1], 100.0, 0.15, 0.45)
        try:
            v = pg.deform(args["mesh"], [force], **args["options"])
            print("ok", float(abs(v).max()))
        except pg.ProxygridError as err:
            print(type(err).__name__, isinstance(err, MemoryError), err)
""")


def limited(mode, headroom_mib, args):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    import json

    run = subprocess.run([sys.executable, "-c", CHILD, mode, str(headroom_mib), json.dumps(args)],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    return run


@pytest.mark.parametrize("option, value", [("--resolution", "30001"), ("--spacing", "1e-5")])
def test_cli_refuses_a_grid_beyond_the_memory_limit(tmp_path, option, value):
    out = tmp_path / "out"
    run = limited("cli", 1024, ["deform", str(SHEET), *FORCE, option, value, "--out", str(out)])
    assert run.stdout.strip().splitlines()[-1] == "status 2", run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith(f"proxygrid: error: {option}={value.replace('1e-5', '1e-05')}: a ")
    assert "proxy grid" in lines[0] and "needs about" in lines[0] and "(RLIMIT_AS)" in lines[0]
    assert not out.exists()


def test_cli_the_same_run_fits_a_larger_limit(tmp_path):
    # resolution 129 needs about 90 MiB: refused with 40 MiB to spare, written with 1 GiB
    need = sum(budget.grid_need((129, 129), "sphere"))
    assert 60 * 2**20 < need < 200 * 2**20
    args = ["deform", str(SHEET), *FORCE, "--resolution", "129", "--quiet"]
    small = limited("cli", 40, [*args, "--out", str(tmp_path / "a")])
    assert small.stdout.strip().splitlines()[-1] == "status 2", small.stderr
    assert small.stderr.startswith("proxygrid: error: --resolution=129: a 129 x 129 proxy grid needs about")
    assert len(small.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists()
    big = limited("cli", 1024, [*args, "--out", str(tmp_path / "b")])
    assert big.stdout.strip().splitlines()[-1] == "status 0", big.stderr
    assert (tmp_path / "b" / "sheet.static.obj").is_file()


@pytest.mark.parametrize("options", [{"resolution": 30001}, {"spacing": 1e-5}])
def test_api_refuses_with_a_proxygrid_error(options):
    run = limited("api", 1024, {"mesh": str(SHEET), "options": options})
    last = run.stdout.strip().splitlines()[-1]
    name, value = next(iter(options.items()))
    assert last.startswith(f"ProxygridMemoryError True {name}={value:g}: a "), run.stdout + run.stderr
    assert "available (RLIMIT_AS)" in last


def test_api_the_same_deform_fits_a_larger_limit():
    assert limited("api", 40, {"mesh": str(SHEET), "options": {"resolution": 129}}).stdout.startswith(
        "ProxygridMemoryError True resolution=129")
    ok = limited("api", 1024, {"mesh": str(SHEET), "options": {"resolution": 129}}).stdout.split()
    assert ok[0] == "ok" and 0 < float(ok[1]) < 2


def test_scene_refuses_before_reading_the_mesh(monkeypatch):
    monkeypatch.setattr(footprint, "available_memory", lambda: footprint.Available(10 * 2**20, "cgroup"))
    force = pg.Force([0, 0, 0], [0, 0, -1], 100.0, 0.15, 0.45)
    with pytest.raises(pg.ProxygridMemoryError, match=r"^resolution=65: a 65 x 65 proxy grid .* \(cgroup\)"):
        pg.Scene("no-such-file.obj", forces=[force], resolution=65)


def test_available_memory_honours_rlimit_as():
    have = footprint.available_memory()
    assert have.bytes > 0 and have.source in ("cgroup", "RAM", "RLIMIT_AS", "unknown")
    run = limited("api", 300, {"mesh": str(SHEET), "options": {"resolution": 33}})
    assert run.stdout.split()[0] == "ok"


def test_the_factorization_checks_its_own_fill(monkeypatch):
    import numpy as np

    from solver import Coefficients, SolverMemoryError, static_solve

    monkeypatch.setattr(footprint, "available_memory", lambda: footprint.Available(2**20, "RAM"))
    with pytest.raises(SolverMemoryError, match=r"factorizing a system of 3969 unknowns: needs about"):
        static_solve(np.ones((65, 65)), 1 / 64, Coefficients())


def test_a_memory_error_inside_the_solve_is_one_line(tmp_path, monkeypatch, capsys):
    import proxygrid.pipeline.solve

    def boom(*args, **kwargs):
        raise MemoryError("Unable to allocate 6.71 GiB for an array with shape (30001, 30001) and data type float64")

    monkeypatch.setattr(proxygrid.pipeline.solve, "_static", boom)
    out = tmp_path / "out"
    assert main(["deform", str(SHEET), *FORCE, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["proxygrid: error: solving on a 33 x 33 proxy grid: out of memory: Unable to allocate 6.71 GiB "
                   "for an array with shape (30001, 30001) and data type float64"]
    assert not out.exists()


def test_a_memory_error_anywhere_is_one_line(tmp_path, monkeypatch, capsys):
    import proxygrid.io.files

    def boom(*args, **kwargs):
        raise MemoryError()

    monkeypatch.setattr(proxygrid.io.files, "save_mesh", boom)
    out = tmp_path / "out"
    assert main(["deform", str(SHEET), *FORCE, "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["proxygrid: error: out of memory: MemoryError"]
    assert not out.exists()


def test_many_substeps_warn_when_the_scene_is_made():
    force = pg.Force([0, 0, 0], [0, 0, -1], 100.0, 0.15, 0.45)
    with pytest.warns(pg.ProxygridWarning, match=r"^dt=1e-07: 416667 substeps a frame at fps=24 .* about [\d.]+ min"):
        scene = pg.Scene(SHEET, pg.Material(damping=0.0), [force], dt=1e-7)
    assert scene.summary()["substeps"] == 0
    frame = next(scene.frames(1, 1))  # the rest frame: no substep, but its stats say it
    assert any("416667 substeps" in w for w in frame.stats.warnings)
    with warnings.catch_warnings():
        warnings.simplefilter("error", pg.ProxygridWarning)
        pg.Scene(SHEET, pg.Material(), [force])  # the defaults: 10 substeps, no warning


def test_cli_warns_before_the_first_substep(tmp_path, monkeypatch, capsys):
    from solver import Stepper

    def first_step(self, *args, **kwargs):
        print("FIRST SUBSTEP", file=sys.stderr)
        raise KeyboardInterrupt

    monkeypatch.setattr(Stepper, "step", first_step)
    status = main(["deform", str(SHEET), *FORCE, "--frames", "1:3", "--dt", "1e-7", "--damping", "0",
                   "--out", str(tmp_path / "out")])
    assert status == 130
    err = capsys.readouterr().err
    warning = err.index("proxygrid: warning: dt=1e-07: 416667 substeps a frame")
    assert warning < err.index("FIRST SUBSTEP")


def test_max_substeps_refuses(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["deform", str(SHEET), *FORCE, "--frames", "1:3", "--dt", "1e-7", "--max-substeps", "1000",
                 "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "proxygrid: error: --max-substeps=1000: dt=1e-07 at fps=24 needs 416667 substeps a frame, more than 1000; "
        "use a dt of at least 4.17e-05"]
    assert not out.exists()
    assert main(["deform", str(SHEET), *FORCE, "--frames", "1:2", "--max-substeps", "10", "--quiet",
                 "--out", str(out)]) == 0


def test_max_substeps_in_a_scene_file_and_the_api(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(textwrap.dedent(f"""
        mesh = "{SHEET.as_posix()}"
        frames = [1, 2]
        dt = 1e-4
        max_substeps = 100
        [[force]]
        center = [0, 0, 0]
        direction = [0, 0, -1]
        magnitude = 1.0
        force_radius = 0.1
        deform_radius = 0.3
    """))
    assert main(["run", str(scene), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"proxygrid: error: {scene}: max_substeps=100: dt=0.0001 at fps=24 needs 417 substeps a frame, "
                   "more than 100; use a dt of at least 0.000417"]
    assert main(["run", str(scene), "--out", str(tmp_path / "out"), "--max-substeps", "1000", "--quiet"]) == 0
    force = pg.Force([0, 0, 0], [0, 0, -1], 1.0, 0.1, 0.3)
    for bad in (0, 2.5, True):
        with pytest.raises(pg.SceneError, match=r"^max_substeps=.*: expected an integer >= 1"):
            pg.Scene(SHEET, forces=[force], max_substeps=bad)
