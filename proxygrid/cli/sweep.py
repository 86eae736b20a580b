"""The commands ``sweep`` (a parameter sweep of a scene file) and ``render`` (a finished run's frames
drawn again), both in parallel on Dask: ``--workers N`` (a LocalCluster, default the number of cores;
0: this process, no Dask) or ``--scheduler tcp://host:port`` (an existing cluster).

``sweep`` takes ``run``'s own options (`proxygrid.cli.parser` builds both with the same functions),
so every frames, output and render option of ``run`` means the same here, per case.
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

from .._errors import ProxygridError
from .options import EXIT_INTERRUPTED, EXIT_OK, PROG, CommandError

__all__ = ["EXIT_CASES_FAILED", "cmd_render", "cmd_sweep"]

#: ``sweep``'s exit status when some case failed.
EXIT_CASES_FAILED = 1


def _say(quiet: bool) -> Callable[[str], None] | None:
    return None if quiet else (lambda line: print(f"{PROG}: {line}", file=sys.stderr, flush=True))


def cmd_sweep(args: argparse.Namespace) -> int:
    """``proxygrid sweep SCENE.toml --set KEY=VALUES ...``."""
    from ..farm.cluster import client_for, require_dask, worker_count
    from ..farm.cases import parse_set
    from ..farm.sweep import TABLE, prepare_sweep, run_sweep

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
        from .render import check_movie_name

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
    from ..farm.cluster import run_tasks
    from ..farm.render_dir import render_part
    from ..farm.case import error_line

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
    from .commands import _render_values
    from .render import check_movie_name, check_movie_tools
    from ..farm.cluster import client_for, require_dask, worker_count
    from ..farm.render_dir import prepare_render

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
        from ..render.frames import write_movie

        write_movie([Path(f) for f in files], args.movie, fps=record.fps)
    if not args.quiet:
        names = Path(files[0]).name if len(files) == 1 else f"{Path(files[0]).name} ... {Path(files[-1]).name}"
        print(f"wrote {len(files)} images to {Path(args.folder)}{os.sep} ({names})")
    return EXIT_OK
