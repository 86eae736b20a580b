"""The commands ``sweep`` (a parameter sweep of a scene file) and ``render`` (a finished run's frames
drawn again), both in parallel on Dask: ``--workers N`` (a LocalCluster, default the number of cores;
0: this process, no Dask) or ``--scheduler tcp://host:port`` (an existing cluster).

``sweep`` takes ``run``'s own options (its parser is built by the same functions, `proxygrid.cli`
passes them in), so every frames, output and render option of ``run`` means the same here, per case.
Exit status: 0 every case ok, 1 some case failed (the table says which and why), 2 bad input, 130
interrupted (the finished cases stay complete, the table lists them).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._errors import ProxygridError
from .cli_options import EXIT_INTERRUPTED, EXIT_OK, PROG, CommandError, integer

__all__ = ["EXIT_CASES_FAILED", "add_render", "add_sweep", "cmd_render", "cmd_sweep"]

#: ``sweep``'s exit status when some case failed.
EXIT_CASES_FAILED = 1


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("where it runs (Dask; needs the dask extra: pip install -e \".[dask]\")")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=integer, metavar="N",
                       help="start a local Dask cluster of N worker processes (default: the number of cores; "
                            "0: in this process, one after another, without Dask)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="use a running Dask cluster (dask scheduler / dask worker; the workers need "
                            "proxygrid installed and the files at the same paths)")


def add_sweep(commands: argparse._SubParsersAction, run_options: Callable[[argparse.ArgumentParser], None],
              formatter: Any) -> None:
    """The ``sweep`` parser: ``run``'s options (``run_options``), --set and where it runs."""
    sweep = commands.add_parser(
        "sweep", help="run a scene file for every combination of parameter values, in parallel (Dask)",
        formatter_class=formatter, allow_abbrev=False,
        description="Run SCENE.toml once per case, the cartesian product of the --set values (and of the "
                    "file's [sweep] table): case k goes to DIR/case-000k/ as 'proxygrid run' writes it, and "
                    "DIR/sweep.csv gets a row per case with its values and figures.")
    sweep.add_argument("scene", type=Path, metavar="SCENE.toml", help="the scene file")
    sweep.add_argument("--set", action="append", metavar="KEY=VALUES", default=[],
                       help="a scene key and its values: v1,v2,... or start:stop:count, e.g. material.b=0.5,1,2 "
                            "or force[0].magnitude=10:40:4 (force[i] counts from 0); repeat for more keys")
    run_options(sweep)
    _cluster_options(sweep)
    sweep.set_defaults(handler=cmd_sweep)


def add_render(commands: argparse._SubParsersAction, render_options: Callable[[argparse.ArgumentParser], None],
               formatter: Any) -> None:
    """The ``render`` parser: the render options of ``run`` and where it runs."""
    render = commands.add_parser(
        "render", help="render the frames a finished run wrote (as --render), in parallel (Dask)",
        formatter_class=formatter, allow_abbrev=False,
        description="Render the frames of the run in DIR (read from its run record, DIR/<mesh name>.run.json) to "
                    "DIR/<mesh name>.0001.png, ... with the camera and options --render would use; render "
                    "options given here replace the run's.")
    render.add_argument("folder", type=Path, metavar="DIR", help="a run's output folder")
    render.add_argument("--name", metavar="MESH", help="the mesh name of the run, when DIR holds several runs")
    render.add_argument("--overwrite", action="store_true", help="replace existing images")
    render.add_argument("-q", "--quiet", action="store_true", help="no progress lines and no summary")
    render_options(render)
    _cluster_options(render)
    render.set_defaults(handler=cmd_render)


def _say(quiet: bool) -> Callable[[str], None] | None:
    return None if quiet else (lambda line: print(f"{PROG}: {line}", file=sys.stderr, flush=True))


def cmd_sweep(args: argparse.Namespace) -> int:
    """``proxygrid sweep SCENE.toml --set KEY=VALUES ...``."""
    from .dask_cluster import client_for, require_dask, worker_count
    from .sweep_cases import parse_set
    from .sweep_driver import TABLE, prepare_sweep, run_sweep

    sets: dict[str, list[Any]] = {}
    for text in args.set:
        try:
            key, values = parse_set(text)
        except ProxygridError as err:
            raise CommandError(f"--set: {err}") from None
        if key in sets:
            raise CommandError(f"--set: {key}: given twice")
        sets[key] = values
    if args.movie is not None:
        from .cli_render import check_movie_name

        check_movie_name(args.movie)
    if args.scheduler is not None or worker_count(args.workers) > 0:
        require_dask("--scheduler" if args.scheduler is not None else "--workers")
    sw = prepare_sweep(args.scene, sets, args)
    with client_for(args.workers, args.scheduler) as client:
        rows, cut = run_sweep(sw, client, say=_say(args.quiet))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "cancelled")}
    if cut:
        print(f"{PROG}: interrupted; {counts['ok'] + counts['failed']} of {len(rows)} cases finished, "
              f"{counts['cancelled']} cancelled (listed in {sw.out / TABLE})", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        print(f"wrote {len(rows)} cases to {sw.out}{os.sep} ({TABLE}): {counts['ok']} ok, {counts['failed']} failed")
    return EXIT_OK if counts["failed"] == 0 else EXIT_CASES_FAILED


def _run_parts(client: Any, parts: list[Any], say: Callable[[str], None] | None) -> tuple[list[str], list[str], bool]:
    from .dask_cluster import run_tasks
    from .render_dir import render_part
    from .sweep_run import error_line

    files: list[list[str]] = [[] for _ in parts]
    errors: list[str] = []

    def on_result(i: int, result: dict[str, Any]) -> None:
        if "error" in result:
            errors.append(result["error"])
            return
        files[i] = result["files"]
        if say is not None:
            say(f"part {i + 1}/{len(parts)}: {len(result['files'])} images ({result['rendered']} rendered, "
                f"{result['copied']} copied)")

    left = run_tasks(client, _Guarded(render_part, error_line), parts, on_result,
                     lambda i, err: {"error": f"part {i + 1}: lost on its worker: {error_line(err)}"})
    return [f for part in files for f in part], errors, bool(left)


class _Guarded:
    """A task whose error comes back as {"error": its line} (picklable for Dask)."""

    def __init__(self, task: Callable[[Any], Any], wording: Callable[[BaseException], str]) -> None:
        self.task, self.wording = task, wording

    def __call__(self, item: Any) -> Any:
        try:
            return self.task(item)
        except Exception as err:  # noqa: BLE001 - reported by the command
            return {"error": self.wording(err)}


def cmd_render(args: argparse.Namespace) -> int:
    """``proxygrid render DIR``."""
    from .cli_commands import _render_values
    from .cli_render import check_movie_name, check_movie_tools
    from .dask_cluster import client_for, require_dask, worker_count
    from .render_dir import prepare_render

    if args.movie is not None:
        check_movie_name(args.movie)
        check_movie_tools(args.movie)
    local = args.scheduler is None
    if not local or worker_count(args.workers) > 0:
        require_dask("--workers" if local else "--scheduler")
    overrides = _render_values(args, {})
    try:
        if local:
            record, parts = prepare_render(args.folder, args.name, overrides, args.overwrite,
                                           max(1, worker_count(args.workers)))
        with client_for(args.workers, args.scheduler) as client:
            if not local:
                workers = len(client.scheduler_info().get("workers", {})) or 1
                record, parts = prepare_render(args.folder, args.name, overrides, args.overwrite, workers)
            files, errors, cut = _run_parts(client, parts, _say(args.quiet))
    except ProxygridError as err:
        raise CommandError(str(err)) from None
    if cut:
        print(f"{PROG}: interrupted; {len(files)} images written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if errors:
        raise CommandError(errors[0])
    if args.movie is not None:
        from .render import write_movie

        write_movie([Path(f) for f in files], args.movie, fps=record.fps)
    if not args.quiet:
        names = Path(files[0]).name if len(files) == 1 else f"{Path(files[0]).name} ... {Path(files[-1]).name}"
        print(f"wrote {len(files)} images to {Path(args.folder)}{os.sep} ({names})")
    return EXIT_OK
