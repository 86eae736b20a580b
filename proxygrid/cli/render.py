"""Rendering a command's frames: the frames held for it, the render call and the movie.

``proxygrid.render.frames`` (pyvista, vtk) is imported by these functions only, when something renders.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .._errors import ProxygridError
from .options import PROG, CommandError, one_flag
from .report import progress, record

#: What a held frame keeps of its stats when the grid is drawn.
GRID_KEYS = ("grids", "grid_displacement")


def glue_axis_values(argv: list[str] | tuple[str, ...]) -> list[str]:
    """'--up -z' -> '--up=-z' (argparse would read '-z' as an option)."""
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        if args[i] == "--":
            out.extend(args[i:])
            break
        if args[i] == "--up" and i + 1 < len(args) and args[i + 1] in ("-x", "-y", "-z"):
            out.append(f"--up={args[i + 1]}")
            i += 2
            continue
        out.append(args[i])
        i += 1
    return out


def check_movie_name(movie: Path) -> None:
    """One line (CommandError) for a --movie that is not a .gif or .mp4 file."""
    from .options import CommandError

    if movie.suffix.lower() not in (".gif", ".mp4"):
        raise CommandError(f"--movie: {movie}: a movie must end in .gif or .mp4")


def check_movie_tools(movie: Path) -> None:
    """A clear one-line error before any work when the movie extra is missing."""
    import importlib.util

    needed = ["imageio"] + (["imageio_ffmpeg"] if movie.suffix.lower() == ".mp4" else [])
    missing = []
    for module in needed:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(module.replace("_", "-"))
    if missing:
        raise CommandError(f"--movie: needs {' and '.join(missing)}: install them with "
                           f"python -m pip install -e \".[movie]\" (or pip install {' '.join(missing)})")


def checked_options(options: Any) -> Any:
    """The RenderOptions checked by the renderer (colors need pyvista), a bad one naming its flag;
    then the renderer is set up (`proxygrid.render.stage.warm_up`)."""
    from ..render import frames as render  # loads pyvista and vtk: only when rendering

    try:
        checked = render.check_options(options)
    except ProxygridError as err:
        raise CommandError(f"--{one_flag(str(err))}") from None
    # the render window, its OpenGL context and the shaders, made now with the libraries just
    # loaded: the first image then costs about what a later one does
    render.warm_up()
    return checked


class HeldFrames:
    """The frames of a run, kept for the render after the mesh frames are written: each frame as the
    rows that differ from the rest mesh (exactly), unchanged frames sharing the arrays of the one before."""

    def __init__(self, rest: Any, grid: bool) -> None:
        self.rest, self.grid = rest, grid
        self.frames: list[tuple] = []
        self._last: Any = None

    def add(self, frame: Any) -> None:
        import numpy as np

        stats = record(frame.stats, GRID_KEYS) if self.grid else {}
        if self._last is not None and frame.vertices is self._last.vertices:
            self.frames.append((frame.number, None, None, None, stats))
        else:
            rows = np.flatnonzero(np.any(frame.vertices != self.rest, axis=1) | np.any(frame.displacement != 0, axis=1))
            v, d = frame.vertices[rows].copy(), frame.displacement[rows].copy()
            self.frames.append((frame.number, rows, v, d, stats))
        self._last = frame

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[Any]:
        import numpy as np

        from ..scene.scene import Frame

        vertices = displacement = None
        for number, rows, v, d, stats in self.frames:
            if rows is not None:
                vertices, displacement = self.rest.copy(), np.zeros_like(self.rest)
                vertices[rows], displacement[rows] = v, d
                vertices.flags.writeable = displacement.flags.writeable = False
            yield Frame(number, vertices, displacement, dict(stats))


def render_frames(job: Any, scene: Any, held: HeldFrames, images: list[Path],
                  on_frame: Callable[[Any, str], None]) -> Any:
    """The one call of `proxygrid.render.frames.render_frames`, with the job's RenderOptions."""
    from ..render import frames as render

    return render.render_frames(held, job.out, scene=scene, options=job.render, paths=images,
                                overwrite=job.overwrite, on_frame=on_frame)


def render_held(job: Any, scene: Any, held: HeldFrames, images: list[Path], records: list[dict[str, Any]]) -> Any:
    """Render the held frames (and join the movie); the render's totals, or None when interrupted."""
    from ..render import frames as render

    started = time.perf_counter()
    bar = progress(len(images), job.quiet, "render")
    done: list[str] = []

    def on_frame(frame: Any, status: str) -> None:
        records[len(done)]["image"] = str(images[len(done)])
        records[len(done)]["stats"]["render"] = status
        done.append(status)
        if bar is not None:
            bar.update()

    try:
        try:
            result = render_frames(job, scene, held, images, on_frame)
        finally:
            if bar is not None:
                bar.close()
        movie_seconds = 0.0
        if job.movie is not None:
            t = time.perf_counter()
            render.write_movie(result.files, job.movie, fps=scene.fps)
            movie_seconds = time.perf_counter() - t
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; all {len(records)} frames written, {len(done)} of {len(images)} images",
              file=sys.stderr)
        return None
    return {"images": len(result.files), "rendered": result.rendered, "copied": result.copied,
            "movie": None if job.movie is None else str(job.movie), "movie_seconds": movie_seconds,
            "seconds": time.perf_counter() - started}
