"""Safe outputs and farm progress (issue 17): symlinked targets written through, ``--json -`` on
stdout, bad targets refused before anything is written, progress lines on a stderr that is a pipe."""

import json
import os
import subprocess
import sys

import pytest

from _assets import write_quad_obj
from proxygrid.cli.main import main

FLAGS = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50", "--force-radius", "0.3",
         "--deform-radius", "0.7", "--resolution", "9"]


@pytest.fixture
def sheet(tmp_path):
    return write_quad_obj(tmp_path / "sheet.obj")


def test_a_symlinked_json_target_stays_a_link_and_its_file_holds_the_json(tmp_path, sheet):
    real = tmp_path / "reports" / "run.json"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "latest.json"
    link.symlink_to(real)
    assert main(["deform", str(sheet), *FLAGS, "--out", str(tmp_path / "out"), "--json", str(link),
                 "--overwrite", "-q"]) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads(real.read_text())["command"] == "deform"
    assert sorted(p.name for p in real.parent.iterdir()) == ["run.json"]  # no temporary file left


def test_json_dash_prints_valid_json_on_stdout_and_nothing_else(tmp_path, sheet, capsys):
    assert main(["deform", str(sheet), *FLAGS, "--frames", "1:3", "--out", str(tmp_path / "out"),
                 "--json", "-"]) == 0
    out, err = capsys.readouterr()
    report = json.loads(out)
    assert [f["number"] for f in report["frames"]] == [1, 2, 3]
    assert "wrote 3 frames" in err
    assert not (tmp_path / "-").exists() and not (tmp_path / "out" / "-").exists()


def test_a_fifo_json_target_is_written_in_place(tmp_path, sheet):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    reader = subprocess.Popen([sys.executable, "-c", f"print(open({str(fifo)!r}).read(), end='')"],
                              stdout=subprocess.PIPE, text=True)
    assert main(["deform", str(sheet), *FLAGS, "--out", str(tmp_path / "out"), "--json", str(fifo), "-q"]) == 0
    assert json.loads(reader.communicate(timeout=30)[0])["command"] == "deform"
    assert fifo.is_fifo()


@pytest.mark.parametrize("bad", ["missing/run.json", "afile/run.json", "folder"])
def test_a_bad_json_target_exits_2_before_anything_is_written(tmp_path, sheet, capsys, bad):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "folder").mkdir()
    out = tmp_path / "out"
    assert main(["deform", str(sheet), *FLAGS, "--out", str(out), "--json", str(tmp_path / bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("proxygrid: error: ") and len(err.splitlines()) == 1
    assert not out.exists()


def test_a_bad_movie_target_exits_2_before_anything_is_written(tmp_path, sheet, capsys):
    out = tmp_path / "out"
    status = main(["deform", str(sheet), *FLAGS, "--frames", "1:3", "--out", str(out), "--movie",
                   str(tmp_path / "nowhere" / "m.gif")])
    assert status == 2 and "nowhere" in capsys.readouterr().err
    assert not out.exists()


def test_a_cache_target_that_exists_needs_overwrite(tmp_path, sheet, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sheet.pc2").write_text("keep")
    assert main(["deform", str(sheet), *FLAGS, "--frames", "1:3", "--out", str(out), "--format", "pc2"]) == 2
    assert "sheet.pc2: exists" in capsys.readouterr().err
    assert (out / "sheet.pc2").read_text() == "keep" and not (out / "sheet.obj").exists()


def test_a_piped_run_of_40_frames_prints_progress_lines_and_none_when_quiet(tmp_path, sheet):
    def run(*extra):
        return subprocess.run([sys.executable, "-m", "proxygrid", "deform", str(sheet), *FLAGS, "--frames", "1:40",
                               "--out", str(tmp_path / "out"), "--overwrite", *extra],
                              capture_output=True, text=True, timeout=120)

    loud = run()
    assert loud.returncode == 0, loud.stderr
    lines = [ln for ln in loud.stderr.splitlines() if ": frame " in ln]
    assert lines[0].startswith("proxygrid: sheet: frame 1 of 40 (2 %), elapsed ")
    assert lines[-1].startswith("proxygrid: sheet: frame 40 of 40 (100 %)") and "s left" in lines[-1]
    quiet = run("--quiet")
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == ""


def test_progress_lines_come_at_most_once_a_second():
    from proxygrid.cli.report import ProgressLines

    clock = iter([0.0] + [0.3 * k for k in range(1, 41)])
    said = []
    bar = ProgressLines(40, "x", clock=lambda: next(clock))
    import contextlib
    import io

    with contextlib.redirect_stderr(io.StringIO()) as err:
        for _ in range(40):
            bar.update()
    said = [ln.split(" of ")[0].split()[-1] for ln in err.getvalue().splitlines()]
    # 0.3 s a frame: frame 1, then a line once a second has passed (frames 5, 9, ...), and the last
    assert said == ["1", "5", "9", "13", "17", "21", "25", "29", "33", "37", "40"]
