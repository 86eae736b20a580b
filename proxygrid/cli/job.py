"""Running a command's job: check the outputs, compute and write the frames, report.

Frames go to ``DIR/<mesh name>.0001.obj`` (the frame number zero-padded to 4 digits), a static
deformation to ``DIR/<mesh name>.static.obj``, or into one cache (``--format usd|pc2``,
`proxygrid.io.frame_writers`); each file is written atomically, in the input's own numbering. Once every
frame is written, ``DIR/<mesh name>.run.json`` records what ``proxygrid render DIR`` needs to draw
them again (`proxygrid.farm.record`). Every output (frames, cache, images, movie, JSON) is checked
before anything is computed. An interrupted run keeps the frames already written (a cache is not
written) and leaves no partial file. ``--json -`` writes the JSON to stdout, and then the summary
goes to stderr. Each distinct `ProxygridWarning` of
the run is one line on stderr, ``proxygrid: warning: ...``, and the run still exits 0.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..io.atomic import real_target, writes_in_place
from .._errors import ProxygridError, ProxygridWarning
from .options import EXIT_INTERRUPTED, EXIT_OK, PROG, CommandError
from .render import HeldFrames, check_movie_tools, checked_options, render_held
from .report import frame_record, progress, run_record, summary_text, write_json
from ..farm.record import write_run_record
from ..io.frame_writers import frame_path, open_writer, output_format, output_targets


@dataclass
class Job:
    """What a command writes: frames (or the static deformation) of a scene built by ``build``."""

    build: Callable[[], Any]  # -> Scene
    mesh: Path
    frames: tuple[int, int] | None  # None: static
    static_frame: int
    out: Path
    format: str
    json: Path | None
    overwrite: bool
    quiet: bool
    command: str
    scene_file: Path | None = None
    render: Any = None  # RenderOptions when rendering
    movie: Path | None = None
    look: dict[str, Any] | None = None  # the render options asked for (rendering or not), for the run record
    watch: Callable[[Any], None] | None = None  # called with each frame once it is written
    summary: dict[str, Any] | None = None  # the run's summary, set when the run is done


#: ``--json -``: the JSON goes to stdout.
STDOUT = Path("-")


def _prepare_out(job: Job, targets: list[Path]) -> None:
    """Everything that can be said about the outputs before anything is computed."""
    out = job.out
    if out.exists() and not out.is_dir():
        raise CommandError(f"{out}: exists and is not a folder")
    source = job.mesh.resolve()
    for target in targets:
        if target.resolve() == source:
            raise CommandError(f"{target}: is the input mesh; it is never written (choose another --out)")
    json = job.json if job.json != STDOUT else None
    if not job.overwrite:
        replaced = [t for t in [*targets, json] if t is not None and t.exists() and not writes_in_place(t)]
        if replaced:
            existing = replaced[0]
            more = sum(t in targets for t in replaced) - (existing in targets)
            also = f" (and {more} more frame files)" if more > 0 else ""
            raise CommandError(f"{existing}: exists{also}; pass --overwrite to replace")
    for target, what in [(json, "--json names a file"), *((t, "an output file") for t in targets)]:
        if target is not None:
            _check_file_target(target, what, out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        raise CommandError(f"{out}: cannot write there: {err.strerror or err}") from None


def _check_file_target(target: Path, what: str, out: Path) -> None:
    """A file target that cannot be written is said before any work (through its symlinks)."""
    if writes_in_place(target):
        if not os.access(target, os.W_OK):
            raise CommandError(f"{target}: cannot write there: permission denied")
        return
    real = real_target(target)
    if real.is_dir():
        raise CommandError(f"{target}: is a folder ({what})")
    folder = real.parent
    if folder.exists() and not folder.is_dir():
        raise CommandError(f"{target}: {folder} is not a folder")
    if not folder.is_dir():
        if folder.resolve() != out.resolve():
            raise CommandError(f"{target}: the folder {folder} does not exist")
        return  # the output folder, made next
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        raise CommandError(f"{target}: cannot write there: {err.strerror or err}") from None


def execute(job: Job) -> int:
    """Check the outputs, then compute, write and report the job's frames; the exit status."""
    name = job.mesh.stem
    numbers: list[int | None] = (
        [None] if job.frames is None else list(range(job.frames[0], job.frames[1] + 1))
    )
    try:
        output_format(job.format, "--format")
    except ProxygridError as err:
        raise CommandError(str(err)) from None
    targets = output_targets(job.out, name, numbers, job.format)
    images = [frame_path(job.out, name, n, "png") for n in numbers] if job.render is not None else []
    if job.movie is not None:
        if job.frames is None:
            raise CommandError("--movie: a static deformation is one image; pass --frames A:B for a movie")
        check_movie_tools(job.movie)
    created = not job.out.exists()
    _prepare_out(job, [*targets, *images, *([job.movie] if job.movie is not None else [])])
    try:
        return _execute_in(job, name, len(numbers), images)
    except BaseException:
        # a run that fails before writing anything leaves no new, empty folder behind
        if created and job.out.is_dir() and not any(job.out.iterdir()):
            job.out.rmdir()
        raise


def _frames(scene: Any, job: Job) -> Iterator[Any]:
    if job.frames is None:
        yield scene.static(job.static_frame)
    else:
        yield from scene.frames(*job.frames)


def _write_frames(job: Job, scene: Any, name: str, count: int, held: HeldFrames | None) -> Any:
    """Compute and write the frames; (their records, seconds writing, files), or None when interrupted."""
    records: list[dict[str, Any]] = []
    writing = 0.0
    writer = open_writer(job.out, scene.mesh, job.format, fps=scene.fps, static=job.frames is None, name=name)
    bar = progress(count, job.quiet, name)
    try:
        for frame in _frames(scene, job):
            started = time.perf_counter()
            target = writer.add(frame.number, frame.vertices)
            writing += time.perf_counter() - started
            records.append({"number": frame.number, "file": str(target), "stats": frame_record(frame.stats)})
            if held is not None:
                held.add(frame)
            if job.watch is not None:
                job.watch(frame)
            if bar is not None:
                bar.update()
        started = time.perf_counter()
        files = writer.close()
        writing += time.perf_counter() - started
    except KeyboardInterrupt:
        writer.abort()
        if bar is not None:
            bar.close()
        if not writer.entry.sequence:
            print(f"{PROG}: interrupted after {len(records)} of {count} frames; the cache was not written",
                  file=sys.stderr)
            return None
        last = f", the last {records[-1]['file']}" if records else ""
        print(f"{PROG}: interrupted; {len(records)} of {count} frames written{last}", file=sys.stderr)
        return None
    except BaseException:
        writer.abort()
        raise
    if bar is not None:
        bar.close()
    return records, writing, files


def _say_warnings(caught: list[warnings.WarningMessage], said: set[str]) -> None:
    """Each distinct `ProxygridWarning` of a run (not in ``said`` yet) as one line on stderr (also
    under --quiet: they are problems, not progress); any other warning caught is shown as it would
    have been. ``caught`` is emptied."""
    for w in caught:
        if not issubclass(w.category, ProxygridWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)
        elif str(w.message) not in said:
            said.add(str(w.message))
            print(f"{PROG}: warning: {w.message}", file=sys.stderr)
    caught.clear()


def _execute_in(job: Job, name: str, count: int, images: list[Path]) -> int:
    if job.render is not None:
        job.render = checked_options(job.render)
    wall = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ProxygridWarning)
        scene = job.build()
        said: set[str] = set()
        _say_warnings(caught, said)  # what the scene says when made (many substeps) comes before any work
        held = HeldFrames(scene.mesh.vertices, "grid" in job.render.overlays) if job.render is not None else None
        written = _write_frames(job, scene, name, count, held)
    _say_warnings(caught, said)
    if written is None:
        return EXIT_INTERRUPTED
    records, writing, files = written
    write_run_record(job, scene, name)
    rendered = None
    if held is not None:
        rendered = render_held(job, scene, held, images, records)
        if rendered is None:
            return EXIT_INTERRUPTED

    static = records[0]["stats"] if job.frames is None else None
    summary = run_record(scene.summary() if static is None else None, static, writing, time.perf_counter() - wall)
    if rendered is not None:
        summary["time"]["render"] = rendered["seconds"]
        summary["render"] = rendered
    if job.json is not None:
        write_json(job.json, {
            "command": job.command,
            "scene": None if job.scene_file is None else str(job.scene_file),
            "mesh": str(job.mesh),
            "out": str(job.out),
            "static": job.frames is None,
            "frames": records,
            "summary": summary,
        })
    job.summary = summary
    if not job.quiet:
        print(summary_text(job.out, files, summary, frames=count, images=images),
              file=sys.stderr if job.json == STDOUT else sys.stdout)
    return EXIT_OK
