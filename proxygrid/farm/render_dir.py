"""``proxygrid render DIR``: draw the frames a finished run wrote, in parallel, as ``--render`` would.

The run record (`proxygrid.farm.record`) names the input mesh, the frame files, the forces and the
render options. The sequence's look (one camera framed on every frame, one color range) is found
here first, from every frame file in order, exactly as a render of the whole sequence finds it
(`proxygrid.render.frames.sequence_look`); the frames are then drawn in contiguous parts, one task each, on
the workers (or here), each part with that look, so every image is the one ``--render`` on the run
draws. A part reads its own frame files; the rest mesh is loaded once per worker. The proxy-grid
overlay is not available: a run's folder keeps the meshes, not the grids.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .._errors import ProxygridError

__all__ = ["Shown", "prepare_render", "render_part"]

#: Parts per worker: enough to balance, few enough that each part's plotter set-up is small.
PARTS_PER_WORKER = 2


@dataclass(frozen=True)
class Shown:
    """What a render reads of a scene: the rest mesh, the forces, the frame rate."""

    mesh: Any
    forces: list[Any]
    fps: float


@dataclass(frozen=True)
class Part:
    """One task: frames (number, mesh file) to draw to their images with the sequence's look."""

    mesh: str
    forces: list[Any]
    fps: float
    frames: list[tuple[int, str]]
    images: list[str]
    options: Any
    look: Any
    overwrite: bool


def _frame(rest: Any, number: int, path: Path) -> Any:
    from ..io.files import load_mesh
    from ..scene.scene import Frame

    vertices = load_mesh(path).vertices
    if vertices.shape != rest.vertices.shape:
        raise ProxygridError(f"{path}: {len(vertices)} vertices, the run's mesh has {len(rest.vertices)}")
    displacement = vertices - rest.vertices
    vertices.flags.writeable = displacement.flags.writeable = False
    return Frame(number, vertices, displacement, {})


def _frames(rest: Any, frames: list[tuple[int, str]]) -> Any:
    for number, path in frames:
        yield _frame(rest, number, Path(path))


def render_part(part: Part) -> dict[str, Any]:
    """Draw one part (on a worker); the count of images rendered and copied."""
    from ..render.frames import render_frames
    from .case import cached_mesh

    rest, _ = cached_mesh(Path(part.mesh))
    shown = Shown(rest, part.forces, part.fps)
    summary = render_frames(list(_frames(rest, part.frames)), Path(part.images[0]).parent, scene=shown,
                            options=part.options, paths=[Path(p) for p in part.images], overwrite=part.overwrite,
                            look=part.look)
    return {"rendered": summary.rendered, "copied": summary.copied, "files": [str(f) for f in summary.files]}


def prepare_render(folder: Path, name: str | None, overrides: dict[str, Any], overwrite: bool,
                   workers: int) -> tuple[Any, list[Part]]:
    """The run record and the parts of its render, its look found from every frame; ProxygridError
    for a missing record, mesh or frame, a bad option, an existing image without ``overwrite``."""
    from ..io.frame_writers import frame_path
    from ..render.frames import check_options, sequence_look
    from ..render.options import RenderOptions
    from ..render.sequence import Shots
    from ..render.stage import MeshView
    from .record import read_run_record
    from .case import cached_mesh

    from ..cli.options import one_flag

    record = read_run_record(folder, name)
    from ..registry import OUTPUT_FORMATS

    if not OUTPUT_FORMATS[record.format].sequence:
        raise ProxygridError(f"{record.path}: the run wrote a {record.format} cache, not frame files: render it "
                             "with --render on the run, or run it again with --format obj or ply")
    try:
        options = check_options(RenderOptions(**{**record.render, **overrides}))
    except ProxygridError as err:
        raise ProxygridError(f"--{one_flag(str(err))}") from None
    if "grid" in options.overlays:
        raise ProxygridError("--overlays: grid: a run's folder keeps its meshes, not its proxy grids; draw them "
                             "with --render on the run")
    files = [(record_number(record, k), path) for k, path in record.frame_files()]
    missing = next((p for _, p in files if not p.is_file()), None)
    if missing is not None:
        raise ProxygridError(f"{missing}: missing (the run record {record.path.name} lists it)")
    images = [frame_path(record.path.parent, record.name, k, "png") for k, _ in record.frame_files()]
    existing = next((p for p in images if p.exists()), None)
    if existing is not None and not overwrite:
        raise ProxygridError(f"{existing}: exists; pass --overwrite to replace")
    rest, _ = cached_mesh(record.mesh)
    shown = Shown(rest, record.forces, record.fps)
    todo = Shots(shown, [n for n, _ in files], lambda: _frames(rest, [(n, str(p)) for n, p in files]))
    look = sequence_look(todo, MeshView(rest), options)
    count = max(1, min(len(files), workers * PARTS_PER_WORKER))
    bounds = [round(i * len(files) / count) for i in range(count + 1)]
    base = Part(str(record.mesh), record.forces, record.fps, [], [], options, look, overwrite)
    parts = [replace(base, frames=[(n, str(p)) for n, p in files[a:b]], images=[str(p) for p in images[a:b]])
             for a, b in zip(bounds, bounds[1:], strict=False) if b > a]
    return record, parts


def record_number(record: Any, k: int | None) -> int:
    """A frame's number: its own, or the static deformation's frame."""
    return record.static_frame if k is None else k
