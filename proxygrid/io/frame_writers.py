"""Writing a run's frames in a chosen format: a sequence of mesh files or one animated cache.

The formats are `proxygrid.registry.OUTPUT_FORMATS`: ``obj`` and ``ply`` write one file per frame,
``DIR/<mesh>.0001.obj`` (a static deformation ``DIR/<mesh>.static.obj``); ``usd`` writes one
``DIR/<mesh>.usd`` (`proxygrid.io.usd`), ``pc2`` one ``DIR/<mesh>.pc2`` plus the rest mesh
``DIR/<mesh>.obj`` it applies to (`proxygrid.io.pc2`). Every file is in the input's own numbering
(`proxygrid.io.layout`) and written atomically; a cache appears only when its last frame is in.

``write_frames`` is the Python entry point; the command line (`proxygrid.cli.job`) opens a
`FrameWriter` with `open_writer` and hands it frames as they are computed.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ProxygridError
from ..registry import DEFAULT_OUTPUT_FORMAT, OUTPUT_FORMATS, REST_MESH_FORMAT, OutputFormat

__all__ = ["FrameWriter", "MeshSequence", "frame_path", "open_writer", "output_targets", "write_frames"]


def frame_path(out: Path, name: str, frame: int | None, fmt: str) -> Path:
    """DIR/<name>.0001.<fmt> for a frame, DIR/<name>.static.<fmt> for the static deformation."""
    tag = "static" if frame is None else f"{frame:04d}"
    return Path(out) / f"{name}.{tag}.{fmt}"


def output_format(name: str, where: str = "format") -> OutputFormat:
    """The registry entry of format `name`; a ProxygridError naming `where` if unknown or its
    optional dependency is missing."""
    entry = OUTPUT_FORMATS.get(str(name).lower())
    if entry is None:
        raise ProxygridError(f"{where}: expected one of {', '.join(OUTPUT_FORMATS)}, got {name!r}")
    if entry.needs is not None:
        module, extra, package = entry.needs
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise ProxygridError(f"{where}: {entry.name} needs the {extra} extra: python -m pip install -e "
                                 f"\".[{extra}]\" (or pip install {package})")
    return entry


def cache_path(out: Path, name: str, entry: OutputFormat) -> Path:
    """A cache's file: `out` itself when it names a file of the format (``.usda`` too for USD),
    else ``out/<name><suffix>``."""
    out = Path(out)
    suffixes = {entry.suffix, entry.text_suffix}
    return out if out.suffix.lower() in suffixes else out / f"{name}{entry.suffix}"


def output_targets(out: Path, name: str, numbers: list[int | None], fmt: str) -> list[Path]:
    """Every file a run writes: one per frame of `numbers` (None: the static deformation) for a
    sequence, the cache (and its rest mesh) for a cache."""
    entry = OUTPUT_FORMATS[fmt]
    if entry.sequence:
        return [frame_path(out, name, n, fmt) for n in numbers]
    cache = cache_path(out, name, entry)
    return [cache, rest_mesh_path(cache)] if entry.rest_mesh else [cache]


def rest_mesh_path(cache: Path) -> Path:
    """The rest mesh next to a point cache: the cache's path with the rest mesh format's suffix."""
    return cache.with_suffix(OUTPUT_FORMATS[REST_MESH_FORMAT].suffix)


class FrameWriter:
    """Takes a run's frames one by one (``add``), then ``close`` (the files are complete) or ``abort``.

    Parameters
    ----------
    out : Path
        The folder (or, for a cache, its file).
    mesh : Mesh
        The rest mesh: its layout, name and UVs.
    entry : OutputFormat
    fps : float
        Frames per second (a cache's time codes).
    static : bool
        The one frame is a static deformation.
    name : str, optional
        File stem (default: the mesh's name).
    """

    def __init__(self, out: Path, mesh: Any, entry: OutputFormat, *, fps: float, static: bool = False,
                 name: str | None = None) -> None:
        self.out, self.mesh, self.entry, self.fps, self.static = Path(out), mesh, entry, float(fps), static
        self.name = mesh.name if name is None else name
        self.written: list[Path] = []

    def add(self, number: int, vertices: np.ndarray) -> Path:
        """Take frame `number` (positions (n, 3) in the loaded order); the file that holds it."""
        raise NotImplementedError

    def close(self) -> list[Path]:
        """Finish; the files written."""
        return self.written

    def abort(self) -> None:
        """Stop without finishing: a cache is not written (frames of a sequence already written stay)."""


class MeshSequence(FrameWriter):
    """One OBJ or PLY file per frame (`save_mesh`)."""

    def add(self, number: int, vertices: np.ndarray) -> Path:
        from .files import save_mesh

        target = frame_path(self.out, self.name, None if self.static else number, self.entry.name)
        save_mesh(target, self.mesh, vertices)
        self.written.append(target)
        return target


def open_writer(out: Path, mesh: Any, fmt: str, *, fps: float, static: bool = False,
                name: str | None = None) -> FrameWriter:
    """The `FrameWriter` of format `fmt` (a name of `proxygrid.registry.OUTPUT_FORMATS`)."""
    entry = output_format(fmt)
    return entry.writer_class()(out, mesh, entry, fps=fps, static=static, name=name)


def write_frames(target: str | os.PathLike, source: Any, frames: Iterable[Any], *, format: str | None = None,
                 fps: float | None = None) -> list[Path]:
    """Write frames as a sequence of mesh files or one animated cache.

    Parameters
    ----------
    target : str or os.PathLike
        A folder (created if missing): frames go to ``<mesh>.0001.obj`` ..., a cache to
        ``<mesh>.usd`` / ``<mesh>.pc2``. Or a cache's own file: ``anim.usd``, ``anim.usda`` (USD as
        text), ``anim.pc2`` (its rest mesh next to it as ``anim.obj``).
    source : Scene or Mesh (or anything `load_mesh` accepts)
        Gives the rest mesh (and, for a Scene, the fps).
    frames : iterable of Frame or (number, vertices) pairs
        Frames in order, e.g. ``scene.frames(1, 60)``; vertices in the loaded order (n, 3).
    format : {"obj", "ply", "usd", "pc2"}, optional
        Default: from `target`'s suffix (.usd, .usda, .pc2), else "obj".
    fps : float, optional
        Frames per second of a cache's time codes (default: the Scene's, else 24).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ProxygridError
        Unknown format, usd-core missing for "usd", frames of a point cache not consecutive.
    MeshError
        Vertex arrays of the wrong shape; a file that cannot be written.
    """
    from .files import load_mesh

    target = Path(target)
    if format is None:
        by_suffix = {s: n for n, e in OUTPUT_FORMATS.items() if not e.sequence for s in (e.suffix, e.text_suffix) if s}
        format = by_suffix.get(target.suffix.lower(), DEFAULT_OUTPUT_FORMAT)
    mesh = getattr(source, "mesh", None) or load_mesh(source)
    fps = fps if fps is not None else getattr(source, "fps", 24.0)
    folder = target.parent if cache_path(target, mesh.name, output_format(format)) == target else target
    folder.mkdir(parents=True, exist_ok=True)
    writer = open_writer(target, mesh, format, fps=fps)
    try:
        for frame in frames:
            number, vertices = (frame.number, frame.vertices) if hasattr(frame, "vertices") else frame
            writer.add(int(number), vertices)
    except BaseException:
        writer.abort()
        raise
    return writer.close()
