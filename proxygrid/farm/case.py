"""One case of a sweep, as a worker runs it: the scene document built, the run written, its figures.

A case is a full ``proxygrid run`` of its scene document into its own folder (the same `Job` and
`execute`, so its frames are bit for bit those of ``proxygrid run`` on a file holding the case's
values). What is shipped to a worker is the case's small `CaseTask` (the TOML document with its
values, the folder, the command's options); the mesh is read from its path by the worker itself,
loaded and prepared (welded, KD-tree, adjacency) once per worker process and reused by every later
case on that worker (`cached_mesh`). A case never raises: its error is its record's ``error``.
"""

from __future__ import annotations

import argparse
import os
import socket
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ProxygridError

__all__ = ["CaseTask", "Watch", "cached_mesh", "error_line", "run_case"]

#: Meshes a worker keeps loaded (by path, modification time and size), the most recent first out last.
MESH_CACHE_SIZE = 4
_MESHES: OrderedDict[tuple, Any] = OrderedDict()


@dataclass(frozen=True)
class CaseTask:
    """What a worker needs to run one case."""

    index: int  # from 1
    values: dict[str, Any]  # the parameters' values
    scene: str  # the scene file (absolute): relative paths in it are read from its folder
    doc: dict[str, Any]  # its TOML document with the values put in
    out: str  # the case's folder
    args: argparse.Namespace  # the command's options (frames, format, render, overwrite...)


def cached_mesh(path: Path) -> tuple[Any, bool]:
    """(the loaded and prepared Mesh of ``path``, whether this call loaded it) for this process."""
    from ..io.files import load_mesh
    from ..pipeline.select import prepared

    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key in _MESHES:
        _MESHES.move_to_end(key)
        return _MESHES[key], False
    mesh = load_mesh(path)
    prepared(mesh)
    _MESHES[key] = mesh
    while len(_MESHES) > MESH_CACHE_SIZE:
        _MESHES.popitem(last=False)
    return mesh, True


class Watch:
    """The figures of a run, frame by frame: the peak displacement and the frame it settles at (the
    first frame from which every later frame is the same mesh, bit for bit; None if the last frame
    still moved)."""

    def __init__(self) -> None:
        self.peak = 0.0
        self.frames = 0
        self._changed: int | None = None
        self._last: int | None = None
        self._prev: np.ndarray | None = None

    def __call__(self, frame: Any) -> None:
        v, d = frame.vertices, frame.displacement
        if len(d):
            self.peak = max(self.peak, float(np.sqrt(np.einsum("ij,ij->i", d, d).max())))
        if self._prev is None or not (v is self._prev or np.array_equal(v, self._prev)):
            self._changed = frame.number
        self._prev, self._last = v, frame.number
        self.frames += 1

    @property
    def settle_frame(self) -> int | None:
        if self._changed is None or (self.frames > 1 and self._changed == self._last):
            return None
        return self._changed


def error_line(err: BaseException) -> str:
    """An error as the command line words it: one line, naming the file or option."""
    from ..cli.options import CommandError

    if isinstance(err, (CommandError, ProxygridError)) or type(err).__module__.split(".")[0] in ("solver", "transfer"):
        return " ".join(str(err).split())
    if isinstance(err, OSError):
        return f"{err.filename or 'output'}: {err.strerror or err}"
    return f"{type(err).__name__}: {' '.join(str(err).split())}"


def _job(task: CaseTask, watch: Watch) -> tuple[Any, bool]:
    """The case's Job (as ``proxygrid run`` makes it) and whether its mesh was loaded for it."""
    from ..cli.commands import _render_request, _render_values
    from ..cli.job import Job
    from ..cli.options import CommandError
    from ..scene.scenefile import build_scene, spec_from_doc

    args = argparse.Namespace(**vars(task.args))
    out = Path(task.out)
    if args.movie is not None:
        args.movie = out / Path(args.movie).name
    spec = spec_from_doc(task.scene, task.doc)
    frames = args.frames or spec.frames
    if frames is None:
        raise CommandError(f"--frames: {task.scene} sets no frames = [first, last]; pass --frames A:B")
    mesh, loaded = cached_mesh(spec.mesh)
    job = Job(
        build=lambda: build_scene(spec, mesh), mesh=spec.mesh, frames=frames, static_frame=frames[0], out=out,
        format=args.format or spec.output.format, json=None, overwrite=args.overwrite, quiet=True,
        command="sweep", scene_file=Path(task.scene), render=_render_request(args, spec.render), movie=args.movie,
        look=_render_values(args, spec.render), watch=watch)
    return job, loaded


def run_case(task: CaseTask) -> dict[str, Any]:
    """Run one case; its record: status ("ok" or "failed"), error, peak displacement, settle frame,
    frames, solves, substeps, seconds, whether the mesh was loaded or cached, the worker, the folder."""
    from ..cli.job import execute
    from ..cli.options import EXIT_OK

    started = time.perf_counter()
    watch = Watch()
    row: dict[str, Any] = {"status": "failed", "error": "", "mesh": ""}
    try:
        job, loaded = _job(task, watch)
        row["mesh"] = "loaded" if loaded else "cached"
        status = execute(job)
        if status != EXIT_OK:
            raise ProxygridError(f"{task.out}: interrupted")
        summary = job.summary or {}
        row.update(status="ok", solves=int(summary.get("solves", 0)), substeps=int(summary.get("substeps", 0)))
    except Exception as err:  # noqa: BLE001 - a failing case is reported, and the others go on
        row["error"] = error_line(err)
    ok = row["status"] == "ok"
    row.update(peak_displacement=watch.peak if ok else None, settle_frame=watch.settle_frame if ok else None,
               frames=watch.frames, seconds=time.perf_counter() - started,
               worker=f"{socket.gethostname()}:{os.getpid()}", out=task.out)
    return row
