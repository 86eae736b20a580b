"""Running a command's job: check the outputs, compute and write the frames, report.

Frames go to ``DIR/<mesh name>.0001.obj`` (the frame number zero-padded to 4 digits), a static
deformation to ``DIR/<mesh name>.static.obj``; each file is written atomically. An interrupted run
keeps the frames already written and leaves no partial file. Each distinct `ProxygridWarning` of
the run is one line on stderr, ``proxygrid: warning: ...``, and the run still exits 0.
"""

from __future__ import annotations

import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._errors import ProxygridWarning
from .cli_options import EXIT_INTERRUPTED, EXIT_OK, PROG, CommandError
from .cli_render import HeldFrames, check_movie_tools, checked_options, render_held
from .cli_report import frame_record, progress, run_record, summary_text, write_json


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


def frame_path(out: Path, name: str, frame: int | None, fmt: str) -> Path:
    """DIR/<name>.0001.<fmt> for a frame, DIR/<name>.static.<fmt> for the static deformation."""
    tag = "static" if frame is None else f"{frame:04d}"
    return out / f"{name}.{tag}.{fmt}"


def _prepare_out(job: Job, targets: list[Path]) -> None:
    """Everything that can be said about the outputs before anything is computed."""
    out = job.out
    if out.exists() and not out.is_dir():
        raise CommandError(f"{out}: exists and is not a folder")
    source = job.mesh.resolve()
    for target in targets:
        if target.resolve() == source:
            raise CommandError(f"{target}: is the input mesh; it is never written (choose another --out)")
    if not job.overwrite:
        existing = next((t for t in [*targets, job.json] if t is not None and t.exists()), None)
        if existing is not None:
            more = sum(t.exists() for t in targets) - (existing in targets)
            also = f" (and {more} more frame files)" if more > 0 else ""
            raise CommandError(f"{existing}: exists{also}; pass --overwrite to replace")
    if job.json is not None:
        if job.json.is_dir():
            raise CommandError(f"{job.json}: is a folder (--json names a file)")
        if not job.json.parent.is_dir():
            raise CommandError(f"{job.json}: the folder {job.json.parent} does not exist")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        raise CommandError(f"{out}: cannot write there: {err.strerror or err}") from None


def execute(job: Job) -> int:
    """Check the outputs, then compute, write and report the job's frames; the exit status."""
    name = job.mesh.stem
    numbers: list[int | None] = (
        [None] if job.frames is None else list(range(job.frames[0], job.frames[1] + 1))
    )
    targets = [frame_path(job.out, name, n, job.format) for n in numbers]
    images = [frame_path(job.out, name, n, "png") for n in numbers] if job.render is not None else []
    if job.movie is not None:
        if job.frames is None:
            raise CommandError("--movie: a static deformation is one image; pass --frames A:B for a movie")
        check_movie_tools(job.movie)
    created = not job.out.exists()
    _prepare_out(job, [*targets, *images, *([job.movie] if job.movie is not None else [])])
    try:
        return _execute_in(job, name, targets, images)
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


def _write_frames(job: Job, scene: Any, name: str, targets: list[Path], held: HeldFrames | None) -> Any:
    """Compute and write the frames; (their records, seconds writing), or None when interrupted."""
    from .mesh import save_mesh

    records: list[dict[str, Any]] = []
    writing = 0.0
    bar = progress(len(targets), job.quiet, name)
    try:
        for frame, target in zip(_frames(scene, job), targets, strict=True):
            started = time.perf_counter()
            save_mesh(target, scene.mesh, frame.vertices)
            writing += time.perf_counter() - started
            records.append({"number": frame.number, "file": str(target), "stats": frame_record(frame.stats)})
            if held is not None:
                held.add(frame)
            if bar is not None:
                bar.update()
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        last = f", the last {records[-1]['file']}" if records else ""
        print(f"{PROG}: interrupted; {len(records)} of {len(targets)} frames written{last}", file=sys.stderr)
        return None
    if bar is not None:
        bar.close()
    return records, writing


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


def _execute_in(job: Job, name: str, targets: list[Path], images: list[Path]) -> int:
    if job.render is not None:
        job.render = checked_options(job.render)
    wall = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ProxygridWarning)
        scene = job.build()
        said: set[str] = set()
        _say_warnings(caught, said)  # what the scene says when made (many substeps) comes before any work
        held = HeldFrames(scene.mesh.vertices, "grid" in job.render.overlays) if job.render is not None else None
        written = _write_frames(job, scene, name, targets, held)
    _say_warnings(caught, said)
    if written is None:
        return EXIT_INTERRUPTED
    records, writing = written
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
    if not job.quiet:
        print(summary_text(job.out, targets, summary))
    return EXIT_OK
