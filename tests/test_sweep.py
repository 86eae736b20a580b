"""Parameter sweeps and renders of a run's folder on Dask: a LocalCluster of 2 processes, and a
``dask scheduler`` with 2 ``dask worker`` processes started here on 127.0.0.1 (cleaned up always)."""

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from distributed import Client, LocalCluster

import proxygrid as pg
from proxygrid.cli.main import main
from proxygrid.farm.cases import apply, cases, check_keys, parse_set, parse_values, sweep_table

from _sheets import write_sheet

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
SCENE = """
    mesh = "sheet.obj"
    frames = [1, {last}]
    [material]
    b = {b}
    damping = 4.0
    [[force]]
    center = [0, 0, 0]
    direction = [0, 0, -1]
    magnitude = {magnitude}
    force_radius = 0.3
    deform_radius = 0.7
    [grid]
    resolution = 9
    [render]
    size = [160, 120]
"""
PARAMS = {"material.b": [0.5, 1.0, 2.0], "force[0].magnitude": "20:60:2"}
#: Columns that differ between two runs of the same sweep (where and how long).
VARYING = ("seconds", "worker", "mesh", "out")


def write_scene(folder, last=4, b=1.0, magnitude="{1 = 0, 3 = 50}"):
    """The scene file (and its sheet) in ``folder``; ``magnitude`` as TOML text."""
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / "sheet.obj").exists():
        write_sheet(folder / "sheet.obj")
    path = folder / "scene.toml"
    path.write_text(textwrap.dedent(SCENE.format(last=last, b=b, magnitude=magnitude)))
    return path


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` processes on 127.0.0.1; the scheduler's address."""
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info)], env=ENV, cwd=folder, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host", "127.0.0.1",
                 "--nthreads", "1", "--no-dashboard"], env=ENV, cwd=folder, start_new_session=True,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def read_table(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def frame_files(folder):
    return sorted(p.name for p in Path(folder).glob("sheet.*.obj"))


@pytest.fixture(scope="module")
def local_sweep(client, tmp_path_factory):
    """The sweep of 6 cases on the LocalCluster: (scene file, its folder, the rows)."""
    folder = tmp_path_factory.mktemp("local")
    scene = write_scene(folder)
    rows = pg.sweep(scene, PARAMS, client=client, out=folder / "out")
    return scene, folder / "out", rows


def test_six_cases_on_a_local_cluster_are_bit_for_bit_proxygrid_run(local_sweep, tmp_path):
    scene, out, rows = local_sweep
    assert [r["case"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [(r["material.b"], r["force[0].magnitude"]) for r in rows] == [
        (b, m) for b in (0.5, 1.0, 2.0) for m in (20.0, 60.0)]
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows), rows
    for row in rows:
        alone = write_scene(tmp_path / f"alone-{row['case']}", b=row["material.b"],
                            magnitude=repr(row["force[0].magnitude"]))  # the sweep replaces the keyframes
        assert main(["run", str(alone), "--out", str(alone.parent / "out"), "--quiet"]) == 0
        case = Path(row["out"])
        assert case == out / f"case-{row['case']:04d}"
        names = frame_files(case)
        assert names == frame_files(alone.parent / "out") == [f"sheet.000{k}.obj" for k in (1, 2, 3, 4)]
        assert all((case / n).read_bytes() == (alone.parent / "out" / n).read_bytes() for n in names)
        rest = pg.load_mesh(case / "sheet.0001.obj").vertices
        peak = max(np.linalg.norm(pg.load_mesh(case / n).vertices - rest, axis=1).max() for n in names)
        assert row["peak_displacement"] == pytest.approx(peak, rel=1e-12, abs=1e-15)
        assert row["frames"] == 4 and row["solves"] > 0
    # the mesh is loaded and prepared once per worker, then reused by its later cases
    workers = {r["worker"] for r in rows}
    assert sum(r["mesh"] == "loaded" for r in rows) == len(workers) <= 2
    table = read_table(out / "sweep.csv")
    assert [t["case"] for t in table] == ["1", "2", "3", "4", "5", "6"]
    assert float(table[3]["peak_displacement"]) == rows[3]["peak_displacement"]


def test_the_same_sweep_on_a_scheduler_and_two_worker_processes_gives_the_same_table(local_sweep, scheduler,
                                                                                       tmp_path):
    scene, local_out, _ = local_sweep
    out = tmp_path / "farm"
    result = subprocess.run(
        [sys.executable, "-m", "proxygrid", "sweep", str(scene), "--set", "material.b=0.5,1.0,2.0",
         "--set", "force[0].magnitude=20:60:2", "--scheduler", scheduler, "--out", str(out),
         "--json", str(tmp_path / "sweep.json")], capture_output=True, text=True, timeout=120, env=ENV, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"wrote 6 cases to {out}{os.sep} (sweep.csv): 6 ok, 0 failed"
    assert len([line for line in result.stderr.splitlines() if line.startswith("proxygrid: case ")]) == 6
    farm, local = read_table(out / "sweep.csv"), read_table(local_out / "sweep.csv")
    keep = [c for c in local[0] if c not in VARYING]
    assert [{c: r[c] for c in keep} for r in farm] == [{c: r[c] for c in keep} for r in local]
    assert all(r["worker"] for r in farm)
    for r in farm:
        case = Path(r["out"])
        assert all((case / n).read_bytes() == (local_out / case.name / n).read_bytes() for n in frame_files(case))
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data["parameters"] == {"material.b": [0.5, 1.0, 2.0], "force[0].magnitude": [20.0, 60.0]}
    assert [c["case"] for c in data["cases"]] == [1, 2, 3, 4, 5, 6]


def test_a_bad_parameter_fails_its_case_alone(client, tmp_path):
    scene = write_scene(tmp_path)
    rows = pg.sweep(scene, {"material.b": [1.0, -1.0, 2.0]}, client=client, out=tmp_path / "out")
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert rows[1]["error"] == f"{scene}: material: b=-1.0: must be > 0 (stiffness along u)"
    assert frame_files(tmp_path / "out" / "case-0003") == [f"sheet.000{k}.obj" for k in (1, 2, 3, 4)]
    assert not (tmp_path / "out" / "case-0002").exists() or frame_files(tmp_path / "out" / "case-0002") == []
    # the command line: here (--workers 0), exit 1, the table names the case and its error
    status = main(["sweep", str(scene), "--set", "grid.resolution=9,2", "--workers", "0", "--out",
                   str(tmp_path / "cli"), "--quiet"])
    assert status == 1
    table = read_table(tmp_path / "cli" / "sweep.csv")
    assert [(t["case"], t["grid.resolution"], t["status"]) for t in table] == [("1", "9", "ok"), ("2", "2", "failed")]
    assert table[1]["error"].startswith(f"{scene}: grid.resolution=2:")


def _pixels(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGBA"))


def test_render_dir_gives_the_images_of_render_on_the_run(client, tmp_path):
    scene = write_scene(tmp_path, last=6)
    ran, later = tmp_path / "ran", tmp_path / "later"
    assert main(["run", str(scene), "--out", str(ran), "--render", "--background", "#203040", "--quiet"]) == 0
    assert main(["run", str(scene), "--out", str(later), "--background", "#203040", "--quiet"]) == 0
    assert not list(later.glob("*.png"))
    record = json.loads((later / "sheet.run.json").read_text())
    assert record["frames"] == [1, 6] and record["render"]["background"] == "#203040"
    address = client.scheduler.address
    assert main(["render", str(later), "--scheduler", address, "--quiet"]) == 0
    names = [f"sheet.000{k}.png" for k in range(1, 7)]
    assert sorted(p.name for p in later.glob("*.png")) == names
    for name in names:
        a, b = _pixels(ran / name), _pixels(later / name)
        assert a.shape == (120, 160, 4) and np.array_equal(a, b), name
    # the same here, in one process; existing images need --overwrite
    assert main(["render", str(later), "--workers", "0", "--quiet"]) == 2
    assert main(["render", str(later), "--workers", "0", "--overwrite", "--quiet"]) == 0
    assert all(np.array_equal(_pixels(ran / n), _pixels(later / n)) for n in names)


def test_ctrl_c_cancels_the_outstanding_cases_and_keeps_the_finished_ones(tmp_path):
    scene = write_scene(tmp_path, last=12)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "proxygrid", "sweep", str(scene), "--set", "material.damping=1:6:8", "--workers", "1",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=tmp_path,
        start_new_session=True)
    try:
        first = ""
        while not first.startswith("proxygrid: case 1/8"):
            first = proc.stderr.readline()
            assert first or proc.poll() is None, "the sweep ended before its first case"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "proxygrid: interrupted;" in err
    table = read_table(out / "sweep.csv")
    statuses = [t["status"] for t in table]
    # the case that finished first (the cluster may start them in any order) is complete
    finished = int(first.split("case-")[1][:4])
    assert [t["status"] for t in table if int(t["case"]) == finished] == ["ok"], (first, statuses)
    assert "cancelled" in statuses and set(statuses) <= {"ok", "cancelled"}
    for t in table:
        if t["status"] == "ok":  # a finished case is complete: every frame and its run record
            assert frame_files(t["out"]) == [f"sheet.{k:04d}.obj" for k in range(1, 13)]
            assert (Path(t["out"]) / "sheet.run.json").is_file()


def test_values_ranges_and_the_sweep_table(tmp_path):
    assert parse_values("b", "0.5,1,2") == [0.5, 1, 2]
    assert parse_values("m", "10:40:4") == [10.0, 20.0, 30.0, 40.0]
    assert parse_values("m", "3:3:1") == [3.0]
    assert parse_values("scheme", "euler,newmark") == ["euler", "newmark"]
    assert parse_values("force[0].center", "[0, 0, 0], [0.1, 0, 0]") == [[0, 0, 0], [0.1, 0, 0]]
    assert parse_set("force[0].magnitude=10:40:4") == ("force[0].magnitude", [10.0, 20.0, 30.0, 40.0])
    with pytest.raises(pg.ProxygridError, match=r"^'material\.': not a scene key"):
        parse_set("material.=1")
    with pytest.raises(pg.ProxygridError, match="expected KEY=VALUES"):
        parse_set("material.b")
    doc = {"force": [{"magnitude": 1.0}], "sweep": {"material": {"b": [1, 2]}, "force[0].magnitude": "0:10:3"}}
    params = sweep_table("s.toml", doc)
    assert params == {"material.b": [1, 2], "force[0].magnitude": [0.0, 5.0, 10.0]}
    assert len(cases(params)) == 6 and cases(params)[1] == {"material.b": 1, "force[0].magnitude": 5.0}
    assert apply(doc, cases(params)[5]) == {"force": [{"magnitude": 10.0}], "material": {"b": 2}}
    assert doc["force"][0]["magnitude"] == 1.0  # the document itself is left alone
    with pytest.raises(pg.ProxygridError, match=r"s\.toml: force\[1\]\.magnitude: the scene has 1 \[\[force\]\] "):
        check_keys("s.toml", doc, ["force[1].magnitude"])


def test_a_sweep_table_in_the_file_and_clear_errors(tmp_path, monkeypatch, capsys):
    scene = write_scene(tmp_path)
    scene.write_text(scene.read_text() + '\n[sweep]\n"material.b" = [1.0, 2.0]\n')
    assert main(["run", str(scene), "--out", str(tmp_path / "run"), "--quiet"]) == 0  # run ignores [sweep]
    assert main(["sweep", str(scene), "--workers", "0", "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert [t["material.b"] for t in read_table(tmp_path / "out" / "sweep.csv")] == ["1.0", "2.0"]
    capsys.readouterr()
    assert main(["sweep", str(scene), "--workers", "0", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert capsys.readouterr().err.strip() == (f"proxygrid: error: {tmp_path / 'out' / 'sweep.csv'}: exists; "
                                               "pass --overwrite to replace the sweep")
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    assert main(["sweep", str(scene), "--workers", "2", "--out", str(tmp_path / "o2")]) == 2
    assert capsys.readouterr().err.strip() == (
        'proxygrid: error: --workers: needs dask.distributed: install it with python -m pip install -e ".[dask]" '
        '(or pip install "dask[distributed]")')
    assert not (tmp_path / "o2").exists()
