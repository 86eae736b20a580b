"""Up-front limits: what a run would need in memory and time, said before it is allocated or run.

Memory. A proxy grid of M x N nodes needs, while it is built (nodes lifted to the surface, the true
edge, the metric), up to ``GRID_BYTES_PER_NODE`` bytes a node, and its solve what
`solver.footprint.solve_bytes` says (the operator, the state and the factorization, whose fill lies in
the band of the 13-point stencil); a scene's frames add ``FRAME_BYTES_PER_VERTEX`` a vertex. Where
that exceeds the memory the process may still allocate (`solver.footprint.available_memory`: the
cgroup's headroom, MemAvailable or RLIMIT_AS, whichever is smallest) the run is refused with a
`ProxygridMemoryError` naming the option and its value, the estimate and what is available:

- from the options alone, before the mesh is read (`check_options`: ``resolution`` nodes a side, or
  the fewest nodes ``spacing`` gives the smallest deformation radius);
- with the grid's exact size, before any of its arrays is allocated (`check_grid`, from
  `proxygrid.pipeline.grid.build_grid`);
- before each factorization (`solver.footprint.check_factorization`).

A MemoryError that still happens in the pipeline becomes a `ProxygridMemoryError` (`memory_errors`).

Time. A frame is ceil((1/fps)/dt) substeps. More than ``MANY_SUBSTEPS`` a frame (the default dt makes
6 at 24 fps), or an estimated ``SLOW_FRAME_SECONDS`` of solving a frame, warns when the scene is made, before
any substep, with the estimate (`substep_note`); ``max_substeps`` refuses more than that many
(`check_max_substeps`).
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Any, Iterator, Sequence

from solver import footprint

from ._errors import ProxygridMemoryError, SceneError
from ._warn import Note
from .registry import DEFAULT_DT, REGIONS

#: Substeps a frame beyond which a scene warns (100 times the default dt's 10).
MANY_SUBSTEPS = 1000
#: Estimated seconds of solving a frame beyond which a scene warns.
SLOW_FRAME_SECONDS = 60.0
#: Peak bytes a node while a grid is built (measured 360 to 930 on grids of 129 to 1025 a side).
GRID_BYTES_PER_NODE = 1000
#: Bytes a mesh vertex for a frame's buffers (vertices, displacement, welded displacement, rest).
FRAME_BYTES_PER_VERTEX = 4 * 3 * 8


def _unknowns(shape: tuple[int, int], region: str) -> int:
    """The active nodes to expect: every inner node of the box, the inscribed disc of a sphere's grid."""
    inner = max(shape[0] - 2, 0) * max(shape[1] - 2, 0)
    return inner if REGIONS[region].square else int(math.ceil(math.pi / 4 * inner))


def grid_need(shape: tuple[int, int], region: str, factorizations: int = 1) -> tuple[int, int]:
    """(bytes to build the grid, bytes to solve on it) for an (M, N) proxy grid."""
    build = shape[0] * shape[1] * GRID_BYTES_PER_NODE
    bw = footprint.grid_bandwidth(shape[1])
    return build, footprint.solve_bytes(_unknowns(shape, region), bw, 3, factorizations)


def check_grid(shape: tuple[int, int], *, region: str, resolution: int | None, spacing: float | None,
               extra: int = 0, factorizations: int = 1, across: float | None = None) -> None:
    """ProxygridMemoryError when a grid of ``shape`` (and ``extra`` bytes besides) would not fit in
    memory, naming the option that sized it; ``across`` is the region's width (said with spacing)."""
    build, solve = grid_need(shape, region, factorizations)
    need = build + solve + extra
    have = footprint.available_memory()
    if need <= have.bytes:
        return
    option = f"spacing={spacing:g}" if spacing is not None else f"resolution={resolution}"
    width = f" (a region {across:.3g} across)" if across is not None and spacing is not None else ""
    raise ProxygridMemoryError(
        f"{option}: a {shape[0]} x {shape[1]} proxy grid{width} needs about {footprint.gib(need)} "
        f"(building it {footprint.gib(build)}, solving on it {footprint.gib(solve)}), more than the "
        f"{footprint.gib(have.bytes)} of memory available ({have.source}); use a smaller resolution or a "
        "larger spacing")


def _radii(forces: Sequence[Any]) -> list[float]:
    return [float(v) for f in forces for v in f.tracks["deform_radius"].values.ravel()]


def _side(options: Any, radius: float) -> int:
    """Nodes a side of the grid of a deformation ``radius`` on a flat piece: the grid stage's own rule
    (`proxygrid.pipeline.spacing.grid_size`, or `box_grid_size` for the box region)."""
    from .pipeline.spacing import box_grid_size, grid_size

    size = box_grid_size if REGIONS[options.region].square else grid_size
    return size(radius, options.resolution, options.spacing)[1]


def fewest_nodes(options: Any, forces: Sequence[Any]) -> int:
    """Nodes a side the grid has at least, from the options and the forces alone (``resolution``, or
    what ``spacing`` gives the smallest deformation radius)."""
    if options.spacing is None:
        return int(options.resolution)
    return _side(options, min(_radii(forces), default=0.0))


def check_options(options: Any, forces: Sequence[Any], *, vertices: int = 0, factorizations: int = 1) -> None:
    """ProxygridMemoryError, before any work, when even the smallest grid the options give (and the
    frames of a mesh of ``vertices``) would not fit in memory."""
    if not forces:
        return
    n = fewest_nodes(options, forces)
    across = 2 * min(_radii(forces)) if options.spacing is not None else None
    check_grid((n, n), region=options.region, resolution=options.resolution, spacing=options.spacing,
               extra=vertices * FRAME_BYTES_PER_VERTEX, factorizations=factorizations,
               across=across)


def frame_seconds(substeps: int, options: Any, forces: Sequence[Any]) -> tuple[float, int]:
    """(estimated seconds of solving one frame, nodes a side of its grids): every force on its own
    grid of the size the options give its largest radius."""
    total, side = 0.0, 0
    for f in forces:
        radius = max(float(v) for v in f.tracks["deform_radius"].values.ravel())
        n = int(options.resolution) if options.spacing is None else _side(options, radius)
        side = max(side, n)
        total += footprint.substep_seconds(_unknowns((n, n), options.region), footprint.grid_bandwidth(n))
    return substeps * total, side


def substep_note(substeps: int, fps: float, dt: float, options: Any, forces: Sequence[Any]) -> Note | None:
    """The up-front warning of a scene whose frames take far more substeps, or time, than usual."""
    seconds, side = frame_seconds(substeps, options, forces)
    if substeps <= MANY_SUBSTEPS and seconds <= SLOW_FRAME_SECONDS:
        return None
    return Note(
        f"dt={dt:g}: {substeps} substeps a frame at fps={fps:g} (the usual is up to {MANY_SUBSTEPS}; the "
        f"default dt={DEFAULT_DT:.4g} makes {math.ceil((1 / fps) / DEFAULT_DT - 1e-9)}): about {_duration(seconds)} "
        f"of solving a frame on {side} x {side} grids; every scheme is stable at any dt, so a larger dt is safe "
        "(max_substeps refuses such runs)",
        key="many substeps")


def check_max_substeps(max_substeps: Any, substeps: int, fps: float, dt: float) -> int | None:
    """``max_substeps`` validated (None: no limit); SceneError when a frame needs more substeps."""
    if max_substeps is None:
        return None
    if isinstance(max_substeps, bool) or not isinstance(max_substeps, int) or max_substeps < 1:
        raise SceneError(f"max_substeps={max_substeps!r}: expected an integer >= 1")
    if substeps > max_substeps:
        raise SceneError(
            f"max_substeps={max_substeps}: dt={dt:g} at fps={fps:g} needs {substeps} substeps a frame, more "
            f"than {max_substeps}; use a dt of at least {1 / (fps * max_substeps):.3g}")
    return int(max_substeps)


def _duration(seconds: float) -> str:
    if seconds >= 3600:
        return f"{seconds / 3600:.1f} h"
    if seconds >= 60:
        return f"{seconds / 60:.1f} min"
    return f"{seconds:.2g} s"


@contextmanager
def memory_errors(what: str) -> Iterator[None]:
    """A MemoryError inside becomes a ProxygridMemoryError whose one line says what ran out."""
    try:
        yield
    except ProxygridMemoryError:
        raise
    except footprint.SolverMemoryError as err:
        raise ProxygridMemoryError(f"{what}: {err}") from None
    except MemoryError as err:
        detail = " ".join(str(err).split()) or "MemoryError"
        raise ProxygridMemoryError(f"{what}: out of memory: {detail}") from None
