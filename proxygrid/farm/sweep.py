"""A parameter sweep: its cases run on Dask (or here), a folder per case, one table of them all.

``DIR/case-0001/`` ... hold each case's frames (and images), as ``proxygrid run`` writes them, with
its run record (so ``proxygrid render DIR/case-0001`` works); ``DIR/sweep.csv`` (and, with
``--json``, a JSON file) has a row per case: its number, its parameters' values, ``status`` (ok,
failed or cancelled), ``error``, ``peak_displacement`` (the largest vertex displacement of any frame),
``settle_frame`` (the first frame from which the mesh no longer changes; empty if the last frame
still moved), ``frames``, ``solves``, ``substeps``, ``seconds`` (the case's own wall time, on its
worker), ``mesh`` (loaded for this case, or cached from an earlier case on the worker), ``worker``
and ``out``. The table is written when every case has finished, or with the finished ones when
Ctrl-C cancels the rest.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .._errors import ProxygridError
from .case import CaseTask, error_line, run_case

__all__ = ["COLUMNS", "TABLE", "Sweep", "prepare_sweep", "run_sweep", "sweep", "write_table"]

#: The table's file in the sweep's folder.
TABLE = "sweep.csv"
#: The columns after the case number and its parameters.
COLUMNS = ("status", "error", "peak_displacement", "settle_frame", "frames", "solves", "substeps", "seconds",
           "mesh", "worker", "out")


class Sweep:
    """A checked sweep, ready to run: its parameters, its cases and their tasks, its folder."""

    def __init__(self, params: dict[str, list[Any]], tasks: list[CaseTask], out: Path, json_path: Path | None):
        self.params, self.tasks, self.out, self.json = params, tasks, out, json_path

    @property
    def keys(self) -> list[str]:
        return list(self.params)


def prepare_sweep(scene: Path, sets: dict[str, list[Any]], args: argparse.Namespace) -> Sweep:
    """Check a sweep before anything runs: the scene file, its [sweep] and the ``sets`` (which
    replace a key the file sweeps), the frames and the output folder; ProxygridError names the problem."""
    from ..scene.scenefile import read_scene_doc, spec_from_doc
    from .cases import apply, cases, check_keys, sweep_table

    scene = Path(scene)
    doc = read_scene_doc(scene)
    params = {**sweep_table(str(scene), doc), **sets}
    if not params:
        raise ProxygridError(f"--set: {scene} has no [sweep] table; pass --set KEY=VALUES (e.g. material.b=0.5,1,2)")
    check_keys(str(scene), doc, params)
    spec = spec_from_doc(scene, apply(doc, {}))
    if (args.frames or spec.frames) is None:
        raise ProxygridError(f"--frames: {scene} sets no frames = [first, last]; pass --frames A:B")
    out = args.out if args.out is not None else spec.output.dir
    if out is None:
        raise ProxygridError(f"--out: required ({scene} has no [output] dir)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ProxygridError(f"{out}: exists and is not a folder")
    if not args.overwrite:
        for target in (out / TABLE, args.json):
            if target is not None and Path(target).exists():
                raise ProxygridError(f"{target}: exists; pass --overwrite to replace the sweep")
    if args.json is not None and Path(args.json).is_dir():
        raise ProxygridError(f"{args.json}: is a folder (--json names a file)")
    out.mkdir(parents=True, exist_ok=True)
    shipped = argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "handler"})
    tasks = [CaseTask(i, values, str(scene.resolve()), apply(doc, values), str(out / f"case-{i:04d}"), shipped)
             for i, values in enumerate(cases(params), start=1)]
    return Sweep(params, tasks, out, None if args.json is None else Path(args.json))


def _say(row: dict[str, Any], done: int, total: int, keys: list[str]) -> str:
    values = ", ".join(f"{k}={row[k]}" for k in keys)
    if row["status"] != "ok":
        return f"case {done}/{total} failed: case-{row['case']:04d} ({values}): {row['error']}"
    settle = "not settled" if row["settle_frame"] is None else f"settled at frame {row['settle_frame']}"
    return (f"case {done}/{total} ok: case-{row['case']:04d} ({values}): peak {row['peak_displacement']:.6g}, "
            f"{settle}, {row['solves']} solves, {row['seconds']:.2f} s")


def run_sweep(sw: Sweep, client: Any, *, say: Callable[[str], None] | None = None) -> tuple[list[dict], bool]:
    """Run a prepared sweep's cases on ``client`` (None: here); (its rows in case order, whether
    Ctrl-C cut it short). The table files are written either way."""
    from .cluster import run_tasks

    rows: list[dict[str, Any] | None] = [None] * len(sw.tasks)
    done = [0]

    def on_result(i: int, result: dict[str, Any]) -> None:
        task = sw.tasks[i]
        rows[i] = {"case": task.index, **task.values, **result}
        done[0] += 1
        if say is not None:
            say(_say(rows[i], done[0], len(rows), sw.keys))

    def on_lost(i: int, err: BaseException) -> dict[str, Any]:
        return {"status": "failed", "error": f"lost on its worker: {error_line(err)}", "out": sw.tasks[i].out}

    run_tasks(client, run_case, sw.tasks, on_result, on_lost)
    missing = [k for k, row in enumerate(rows) if row is None]  # not run, or cut short before its row
    for i in missing:
        task = sw.tasks[i]
        rows[i] = {"case": task.index, **task.values, "status": "cancelled", "error": "cancelled (Ctrl-C)",
                   "out": task.out}
    write_table(sw, rows)
    return rows, bool(missing)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return repr(value) if isinstance(value, float) else str(value)


def write_table(sw: Sweep, rows: list[dict[str, Any]]) -> None:
    """DIR/sweep.csv (and the JSON file) atomically."""
    from ..io.atomic import write_atomic
    from ..cli.report import write_json

    columns = ["case", *sw.keys, *COLUMNS]
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    data = text.getvalue().encode("utf-8")
    write_atomic(sw.out / TABLE, lambda fh: fh.write(data))
    if sw.json is not None:
        write_json(sw.json, {"parameters": sw.params, "columns": columns,
                             "cases": [{c: row.get(c) for c in columns} for row in rows]})


def sweep(scene: str | Path, params: dict[str, Any] | None = None, client: Any = None, *,
          out: str | Path | None = None, frames: tuple[int, int] | None = None, workers: int | None = None,
          render: bool = False, format: str | None = None, overwrite: bool = False,
          quiet: bool = True) -> list[dict[str, Any]]:
    """Run a parameter sweep of a scene file; the table, a record per case (the columns of sweep.csv).

    Parameters
    ----------
    scene : path
        A TOML scene file; its ``[sweep]`` table, if any, is swept too (``params`` replace its keys).
    params : dict, optional
        ``{"material.b": [0.5, 1, 2], "force[0].magnitude": "10:40:4", ...}``: scene key paths and
        their values (a list, a single value, or "start:stop:count").
    client : distributed.Client, optional
        Where the cases run; default a LocalCluster of ``workers`` processes (the number of cores;
        0 runs the cases here, one after another).
    out, frames, render, format, overwrite
        As ``proxygrid sweep``'s --out, --frames, --render, --format, --overwrite.
    quiet : bool
        No progress line per case on stderr (default).

    Raises
    ------
    ProxygridError
        A bad scene file, parameter, frame range or folder, before any case runs. A case that fails
        is a row whose status is "failed" and whose error says why.
    """
    from ..cli.parser import build_parser
    from .cluster import client_for
    from .cases import check_key, parse_values

    args = build_parser().parse_args(["sweep", str(scene)])
    args.out = None if out is None else Path(out)
    args.frames, args.render, args.format, args.overwrite = frames, render, format, overwrite
    sets = {}
    for key, values in (params or {}).items():
        check_key(key)
        sets[key] = parse_values(key, values) if isinstance(values, str) else (
            list(values) if isinstance(values, (list, tuple)) else [values])
    sw = prepare_sweep(Path(scene), sets, args)
    say = None if quiet else (lambda line: print(line, file=sys.stderr))
    if client is not None:
        return run_sweep(sw, client, say=say)[0]
    with client_for(workers, None) as local:
        return run_sweep(sw, local, say=say)[0]
