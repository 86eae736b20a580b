"""The ``proxygrid`` command line: run a scene file, deform a mesh, run the demo.

::

    proxygrid run SCENE.toml [--out DIR] [--frames A:B] [--format obj|ply] [--json FILE] [--overwrite]
    proxygrid deform MESH --center X,Y,Z --direction X,Y,Z --magnitude M --force-radius r
                          --deform-radius R [--kind sphere|line|radial] [--end X,Y,Z]
                          [--frames A:B | --static] --out DIR [material and scene options]
    proxygrid demo [--out DIR]

Frames go to ``DIR/<mesh name>.0001.obj`` (the frame number zero-padded to 4 digits), a static
deformation to ``DIR/<mesh name>.static.obj``; each file is written atomically. Exit status: 0 on
success, 2 on bad input (one line on stderr, ``proxygrid: error: <file or option>: <problem>``),
130 when interrupted (frames already written stay, no partial file is left).

Importing this module loads only what ``import proxygrid`` loads (numpy, scipy); meshes, trimesh
and the progress bar are imported by the commands that need them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._errors import ProxygridError

__all__ = ["main"]

PROG = "proxygrid"
#: Exit statuses.
EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130
#: Runs of at least this many frames show a progress bar (on a terminal, without --quiet).
PROGRESS_MIN_FRAMES = 5
#: Where ``proxygrid demo`` finds its scene: the project's data/ folder (an editable install).
DEMO_SCENE = Path(__file__).resolve().parents[1] / "data" / "demo.toml"
DEMO_OUT = Path("proxygrid-demo")

#: Python names in library messages -> the flags that set them.
FLAGS = {
    **{name: f"--{name}" for name in ("b", "c", "d", "density", "damping", "su0", "su1", "sv0", "sv1")},
    **{name: f"--{name.replace('_', '-')}" for name in (
        "center", "direction", "magnitude", "force_radius", "deform_radius", "kind", "end", "yield_limit",
        "creep", "fps", "dt", "start_frame", "scheme", "resolution", "spacing", "projection", "region",
        "u_axis")},
}


class CommandError(Exception):
    """Bad input found by the command line: the message is '<file or option>: <problem>'."""


# ----------------------------------------------------------------------------------------------
# option values


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def _vector(text: str) -> list[float]:
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}")
    try:
        return [_number(p) for p in parts]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}") from None


def _frame_range(text: str) -> tuple[int, int]:
    """'A:B' (both included) or 'A' (one frame)."""
    match = re.fullmatch(r"\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected A:B (first and last frame, integers), got {text!r}")
    first = int(match.group(1))
    last = first if match.group(2) is None else int(match.group(2))
    if last < first:
        raise argparse.ArgumentTypeError(f"the last frame {last} comes before the first {first}")
    if first < 0:
        raise argparse.ArgumentTypeError(f"frame numbers name the output files and must be >= 0, got {first}")
    return first, last


# ----------------------------------------------------------------------------------------------
# the parser


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one 'option: problem' line (main prints it)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        message = " ".join(message.split())
        if message.startswith("argument "):
            option, _, problem = message[len("argument "):].partition(": ")
            option = option.split("/")[-1]  # "-q/--quiet" -> "--quiet"
            raise CommandError(f"{option}: {problem}")
        required = re.match(r"the following arguments are required: (.*)", message)
        if required:
            raise CommandError(f"{required.group(1)}: required (see {self.prog} --help)")
        unknown = re.match(r"unrecognized arguments: (.*)", message)
        if unknown:
            raise CommandError(f"{unknown.group(1)}: unknown option (see {self.prog} --help)")
        raise CommandError(message)


_FORMATTER = argparse.HelpFormatter


def _output_options(parser: argparse.ArgumentParser, *, out_help: str) -> None:
    group = parser.add_argument_group("output")
    group.add_argument("--out", type=Path, metavar="DIR", help=out_help)
    group.add_argument("--format", choices=("obj", "ply"), help="file format of the frames (default obj)")
    group.add_argument("--json", type=Path, metavar="FILE", help="write the per-frame stats and the summary as JSON")
    group.add_argument("--overwrite", action="store_true", help="replace existing frame files (and FILE)")
    group.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")


def _size(text: str) -> tuple[int, int]:
    from .render_options import parse_size

    try:
        return parse_size(text)
    except ProxygridError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("size=")) from None


def _camera(text: str) -> Any:
    from .render_options import parse_camera

    try:
        return parse_camera(text)
    except ProxygridError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _overlays(text: str) -> tuple[str, ...]:
    from .render_options import OVERLAYS

    names = tuple(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    bad = [n for n in names if n not in OVERLAYS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"expected some of {','.join(OVERLAYS)} (comma separated), got {text!r}")
    return names


def _render_options(parser: argparse.ArgumentParser, *, demo: bool = False) -> None:
    group = parser.add_argument_group("rendering (PNG images next to the frames; pyvista, off-screen)")
    if demo:
        group.add_argument("--no-render", dest="render", action="store_false",
                           help="write the mesh frames only (the demo renders them by default)")
    else:
        group.add_argument("--render", action="store_true", help="render each frame to DIR/<mesh name>.0001.png")
    group.add_argument("--movie", type=Path, metavar="FILE.gif|FILE.mp4",
                       help="also join the images into a movie (implies --render; needs the movie extra: "
                            "pip install -e \".[movie]\")")
    group.add_argument("--size", type=_size, metavar="WxH", help="image size in pixels (default 1280x720)")
    group.add_argument("--background", metavar="COLOR", help="background color, a name or #rrggbb (default white)")
    group.add_argument("--camera", type=_camera, metavar="VIEW",
                       help="auto (default: from the side the force pushes from), iso, front, back, left, right, "
                            "top, bottom, or px,py,pz:fx,fy,fz:ux,uy,uz (position:focal point:up)")
    which = group.add_mutually_exclusive_group()
    which.add_argument("--overlays", type=_overlays, metavar="LIST",
                       help="what to draw over the mesh: some of spheres,arrow,grid (default spheres,arrow)")
    which.add_argument("--no-overlays", dest="overlays", action="store_const", const=(),
                       help="draw the mesh only")
    group.add_argument("--sphere-style", choices=("wire", "translucent"),
                       help="how the force and deformation spheres are drawn (default wire)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``proxygrid`` command."""
    parser = _Parser(
        prog=PROG,
        description="Elastic deformation of triangle meshes on a virtual (u,v) proxy grid.",
        epilog="Exit status: 0 success, 2 bad input (one line on stderr), 130 interrupted.\n"
               "Run 'proxygrid COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = commands.add_parser(
        "run", help="run a TOML scene file and write its frames", formatter_class=_FORMATTER,
        description="Run a TOML scene file (see the README, 'Scene files') and write its frames to "
                    "DIR/<mesh name>.0001.obj, ...", allow_abbrev=False)
    run.add_argument("scene", type=Path, metavar="SCENE.toml", help="the scene file")
    run.add_argument("--frames", type=_frame_range, metavar="A:B",
                     help="frames to write, both included (default: the file's frames)")
    _output_options(run, out_help="output folder, created if missing (default: the file's [output] dir)")
    _render_options(run)
    run.set_defaults(handler=_cmd_run)

    deform = commands.add_parser(
        "deform", help="push one force into a mesh: a static dent or frames in time",
        formatter_class=_FORMATTER, allow_abbrev=False,
        description="Deform MESH by one force. --static (the default) writes the equilibrium to "
                    "DIR/<mesh name>.static.obj; --frames A:B writes the motion in time to "
                    "DIR/<mesh name>.0001.obj, ... Vectors are X,Y,Z (write --center=-1,0,0 or "
                    "--center -1,0,0).")
    deform.add_argument("mesh", type=Path, metavar="MESH", help="the mesh file (.obj or .ply); never written")
    force = deform.add_argument_group("force (--direction required but for --kind radial, --end for --kind line "
                                      "only; the rest required)")
    force.add_argument("--center", type=_vector, required=True, metavar="X,Y,Z",
                       help="where the force acts (a line force: the segment's first end)")
    force.add_argument("--direction", type=_vector, metavar="X,Y,Z",
                       help="direction the surface is pushed (normalized); a radial force needs none")
    force.add_argument("--magnitude", type=_number, required=True, metavar="M",
                       help="pressure on the loaded area; negative pulls")
    force.add_argument("--force-radius", type=_number, required=True, metavar="r", help="radius of the loaded area")
    force.add_argument("--deform-radius", type=_number, required=True, metavar="R",
                       help="radius of the region that moves")
    force.add_argument("--kind", choices=("sphere", "line", "radial"),
                       help="sphere (default): around --center; line: along the segment from --center to "
                            "--end; radial: along the surface's own normal (negative magnitude sucks in)")
    force.add_argument("--end", type=_vector, metavar="X,Y,Z", help="the segment's second end (--kind line)")
    when = deform.add_mutually_exclusive_group()
    when.add_argument("--frames", type=_frame_range, metavar="A:B", help="write frames A to B (both included)")
    when.add_argument("--static", action="store_true", help="write the static equilibrium (the default)")
    material = deform.add_argument_group("material (default: an isotropic plate b=1, c=2, d=1)")
    for name, text in (("b", "stiffness along u (> 0; default 1)"), ("c", "mixed stiffness (default 2)"),
                       ("d", "stiffness along v (> 0; default 1)"), ("density", "mass per unit area (default 1)"),
                       ("damping", "viscous damping (default 0)"), ("su0", "edge slope toward -u (default 0)"),
                       ("su1", "edge slope toward +u (default 0)"), ("sv0", "edge slope toward -v (default 0)"),
                       ("sv1", "edge slope toward +v (default 0)"),
                       ("yield-limit", "plasticity (--frames): the displacement, a fraction of the deform radius, "
                                       "below which the body stays elastic (default 0)"),
                       ("creep", "plasticity (--frames): how fast per second the displacement beyond the yield "
                                 "becomes permanent (default 0: purely elastic)")):
        material.add_argument(f"--{name}", type=_number, metavar="X", help=text)
    scene = deform.add_argument_group("time and grid")
    scene.add_argument("--fps", type=_number, help="frames per second (default 24)")
    scene.add_argument("--dt", type=_number, help="largest substep in seconds (default 1/240)")
    scene.add_argument("--start-frame", type=_integer, metavar="N", help="the frame showing the rest mesh (default 1)")
    scene.add_argument("--scheme", choices=("euler", "newmark"), help="time scheme (default euler)")
    scene.add_argument("--resolution", type=_integer, metavar="N", help="proxy-grid nodes per side (default 33)")
    scene.add_argument("--spacing", type=_number, metavar="H", help="proxy-grid spacing instead of --resolution")
    scene.add_argument("--projection", choices=("conformal", "planar", "boundary-first"),
                       help="(u,v) flattening (default conformal)")
    scene.add_argument("--region", choices=("sphere", "box"), help="region that moves (default sphere)")
    scene.add_argument("--u-axis", type=_vector, metavar="X,Y,Z", help="3D direction the grid's u follows")
    _output_options(deform, out_help="output folder, created if missing (required)")
    _render_options(deform)
    deform.set_defaults(handler=_cmd_deform)

    demo = commands.add_parser(
        "demo", help="run the demo scene (data/demo.toml)", formatter_class=_FORMATTER, allow_abbrev=False,
        description="Run the demo scene data/demo.toml: a force that ramps up, slides across a wavy "
                    "sheet and lets go. Writes its frames to DIR (default ./proxygrid-demo).")
    demo.add_argument("--frames", type=_frame_range, metavar="A:B", help="frames to write (default 1:60)")
    _output_options(demo, out_help=f"output folder (default ./{DEMO_OUT})")
    _render_options(demo, demo=True)
    demo.set_defaults(handler=_cmd_demo)
    return parser


#: Options that take a value, whose value may start with '-' (a negative number or vector).
_VALUE_OPTIONS = frozenset(
    [*FLAGS.values(), "--frames", "--camera"]
)
_NEGATIVE_VALUE = re.compile(r"-\s*(\d|\.\d)[\d.eE+\-,:\s]*")


def _glue_negative_values(argv: Sequence[str]) -> list[str]:
    """'--center -1,0,0' -> '--center=-1,0,0', which argparse would read as an unknown option."""
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            out.extend(args[i:])
            break
        if token in _VALUE_OPTIONS and i + 1 < len(args) and _NEGATIVE_VALUE.fullmatch(args[i + 1]):
            out.append(f"{token}={args[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


# ----------------------------------------------------------------------------------------------
# commands


@dataclass
class _Job:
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


def _cmd_run(args: argparse.Namespace) -> int:
    from .scenefile import build_scene, read_scene_file

    spec = read_scene_file(args.scene)
    frames = args.frames or spec.frames
    if frames is None:
        raise CommandError(f"--frames: {args.scene} sets no frames = [first, last]; pass --frames A:B")
    out = args.out if args.out is not None else spec.output.dir
    if out is None:
        raise CommandError(f"--out: required ({args.scene} has no [output] dir)")
    return _execute(_Job(
        build=lambda: build_scene(spec), mesh=spec.mesh, frames=frames, static_frame=frames[0], out=out,
        format=args.format or spec.output.format, json=args.json, overwrite=args.overwrite, quiet=args.quiet,
        command="run", scene_file=args.scene, render=_render_request(args, spec.render), movie=args.movie))


def _cmd_demo(args: argparse.Namespace) -> int:
    if not DEMO_SCENE.is_file():
        raise CommandError(f"{DEMO_SCENE}: not found; proxygrid demo runs from the project checkout "
                           "(python -m pip install -e .)")
    args.scene = DEMO_SCENE
    if args.out is None:
        args.out = DEMO_OUT
    status = _cmd_run(args)
    if status == EXIT_OK and not args.quiet:
        print(f"demo frames are in {args.out.resolve()}")
    return status


def _cmd_deform(args: argparse.Namespace) -> int:
    from .model import MATERIAL_FIELDS, Force, Material

    if args.out is None:
        raise CommandError("--out: required (the folder the frames go to)")
    mesh = args.mesh
    if not mesh.exists():
        raise CommandError(f"{mesh}: no such file")
    if mesh.is_dir():
        raise CommandError(f"{mesh}: is a directory, not a mesh file")
    kind = args.kind or "sphere"
    if args.direction is None and kind != "radial":
        raise CommandError(f"--direction: required for a {kind} force (only --kind radial pushes along the "
                           "surface's normal without one)")
    if kind == "line" and args.end is None:
        raise CommandError("--end: required for --kind line (the segment's second end, X,Y,Z)")
    if kind == "line" and args.region == "box":
        raise CommandError("--region: box is the thesis's square around a point; a line force needs --region sphere")
    if kind != "line" and args.end is not None:
        raise CommandError(f"--end: only a line force has an end (pass --kind line; this force's kind is {kind})")
    if args.frames is None and args.creep:
        raise CommandError("--creep: plastic flow takes time; pass --frames A:B (a static deformation is elastic)")
    material_values = {name: getattr(args, name) for name in MATERIAL_FIELDS}
    try:
        material = Material(**{k: v for k, v in material_values.items() if v is not None})
        force = Force(center=args.center, direction=args.direction, magnitude=args.magnitude,
                      force_radius=args.force_radius, deform_radius=args.deform_radius, kind=kind, end=args.end)
    except ProxygridError as err:
        raise CommandError(_as_flags(str(err))) from None
    options = {name: getattr(args, name) for name in ("fps", "dt", "start_frame", "scheme", "resolution",
                                                       "spacing", "projection", "region", "u_axis")}
    options = {k: v for k, v in options.items() if v is not None}

    def build() -> Any:
        from .scene import Scene

        try:
            return Scene(mesh, material=material, forces=[force], **options)
        except ProxygridError as err:
            raise CommandError(_as_flags(str(err))) from None

    start = options.get("start_frame", 1)
    return _execute(_Job(
        build=build, mesh=mesh, frames=args.frames, static_frame=start, out=args.out,
        format=args.format or "obj", json=args.json, overwrite=args.overwrite, quiet=args.quiet,
        command="deform", render=_render_request(args, {}), movie=args.movie))


def _render_request(args: argparse.Namespace, from_file: dict[str, Any]) -> Any:
    """The RenderOptions of a command (the scene file's [render], then the flags), or None: no render."""
    if args.movie is not None:
        if args.movie.suffix.lower() not in (".gif", ".mp4"):
            raise CommandError(f"--movie: {args.movie}: a movie must end in .gif or .mp4")
        if args.movie.is_dir():
            raise CommandError(f"--movie: {args.movie}: is a folder")
    if not (args.render or args.movie is not None):
        return None
    from .render_options import RenderOptions

    flags = {"size": args.size, "background": args.background, "camera": args.camera, "overlays": args.overlays,
             "sphere_style": args.sphere_style}
    values = {**from_file, **{k: v for k, v in flags.items() if v is not None}}
    try:
        return RenderOptions(**values).checked()
    except ProxygridError as err:
        raise CommandError(f"--{_one_flag(str(err))}") from None


def _one_flag(message: str) -> str:
    """'sphere_style=...: problem' -> 'sphere-style: ...: problem'."""
    name, sep, rest = message.partition("=")
    return name.replace("_", "-") + ": " + rest if sep and name.isidentifier() else message


def _as_flags(message: str) -> str:
    """A library message in the command line's words: 'material: b=-1.0: ...' -> '--b=-1.0: ...'."""
    message = " ".join(message.split())
    message = re.sub(r"^(material|force)(?: at frame \S+)?: (?=\w+[=:])", "", message)
    message = re.sub(r"^force\.", "", message)
    match = re.match(r"(\w+)(?=[=:])", message)
    if match and match.group(1) in FLAGS:
        message = FLAGS[match.group(1)] + message[match.end():]
    return message


# ----------------------------------------------------------------------------------------------
# writing frames


def frame_path(out: Path, name: str, frame: int | None, fmt: str) -> Path:
    """DIR/<name>.0001.<fmt> for a frame, DIR/<name>.static.<fmt> for the static deformation."""
    tag = "static" if frame is None else f"{frame:04d}"
    return out / f"{name}.{tag}.{fmt}"


def _prepare_out(job: _Job, targets: list[Path]) -> None:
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


def _progress(total: int, quiet: bool, desc: str) -> Any:
    enabled = not quiet and total >= PROGRESS_MIN_FRAMES and sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, file=sys.stderr, dynamic_ncols=True, leave=False)


def _image_path(out: Path, name: str, frame: int | None) -> Path:
    """DIR/<name>.0001.png for a frame, DIR/<name>.static.png for the static deformation."""
    return frame_path(out, name, frame, "png")


def _check_movie_tools(movie: Path) -> None:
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


class _HeldFrames:
    """The frames of a run, kept for the render after the mesh frames are written: each frame as the
    rows that differ from the rest mesh (exactly), unchanged frames sharing the arrays of the one before."""

    def __init__(self, rest: Any, grid: bool) -> None:
        self.rest, self.grid = rest, grid
        self.frames: list[tuple] = []
        self._last: Any = None

    def add(self, frame: Any) -> None:
        import numpy as np

        stats = {k: frame.stats[k] for k in ("grids", "grid_displacement") if self.grid and k in frame.stats}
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

        from .scene import Frame

        vertices = displacement = None
        for number, rows, v, d, stats in self.frames:
            if rows is not None:
                vertices, displacement = self.rest.copy(), np.zeros_like(self.rest)
                vertices[rows], displacement[rows] = v, d
                vertices.flags.writeable = displacement.flags.writeable = False
            yield Frame(number, vertices, displacement, dict(stats))


def _execute(job: _Job) -> int:
    name = job.mesh.stem
    numbers: list[int | None] = (
        [None] if job.frames is None else list(range(job.frames[0], job.frames[1] + 1))
    )
    targets = [frame_path(job.out, name, n, job.format) for n in numbers]
    images = [_image_path(job.out, name, n) for n in numbers] if job.render is not None else []
    if job.movie is not None:
        if job.frames is None:
            raise CommandError("--movie: a static deformation is one image; pass --frames A:B for a movie")
        _check_movie_tools(job.movie)
    created = not job.out.exists()
    _prepare_out(job, [*targets, *images, *([job.movie] if job.movie is not None else [])])
    try:
        return _execute_in(job, name, targets, images)
    except BaseException:
        # a run that fails before writing anything leaves no new, empty folder behind
        if created and job.out.is_dir() and not any(job.out.iterdir()):
            job.out.rmdir()
        raise


def _execute_in(job: _Job, name: str, targets: list[Path], images: list[Path]) -> int:
    from .mesh import save_mesh

    if job.render is not None:
        from . import render  # loads pyvista and vtk: only when rendering

        try:
            job.render = render.check_options(job.render)
        except ProxygridError as err:
            raise CommandError(f"--{_one_flag(str(err))}") from None

    wall = time.perf_counter()
    scene = job.build()
    records: list[dict[str, Any]] = []
    writing = 0.0
    held = _HeldFrames(scene.mesh.vertices, "grid" in job.render.overlays) if job.render is not None else None
    bar = _progress(len(targets), job.quiet, name)
    try:
        for frame, target in zip(_frames(scene, job), targets, strict=True):
            started = time.perf_counter()
            save_mesh(target, scene.mesh, frame.vertices)
            writing += time.perf_counter() - started
            records.append({"number": frame.number, "file": str(target), "stats": _plain_stats(frame.stats)})
            if held is not None:
                held.add(frame)
            if bar is not None:
                bar.update()
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        last = f", the last {records[-1]['file']}" if records else ""
        print(f"{PROG}: interrupted; {len(records)} of {len(targets)} frames written{last}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if bar is not None:
        bar.close()

    rendered = None
    if held is not None:
        rendered = _render(job, scene, held, images, records)
        if rendered is None:
            return EXIT_INTERRUPTED

    summary = _summary(scene, records, job.frames is None, writing, time.perf_counter() - wall)
    if rendered is not None:
        summary["time"]["render"] = rendered["seconds"]
        summary["render"] = rendered
    if job.json is not None:
        report = {
            "command": job.command,
            "scene": None if job.scene_file is None else str(job.scene_file),
            "mesh": str(job.mesh),
            "out": str(job.out),
            "static": job.frames is None,
            "frames": records,
            "summary": summary,
        }
        _write_json(job.json, report)
    if not job.quiet:
        print(_summary_text(job, targets, summary))
    return EXIT_OK


def _render(job: _Job, scene: Any, held: _HeldFrames, images: list[Path], records: list[dict[str, Any]]) -> Any:
    """Render the held frames (and join the movie); the render's totals, or None when interrupted."""
    from . import render

    started = time.perf_counter()
    bar = _progress(len(images), job.quiet, "render")
    done: list[str] = []

    def on_frame(frame: Any, status: str) -> None:
        records[len(done)]["image"] = str(images[len(done)])
        records[len(done)]["stats"]["render"] = status
        done.append(status)
        if bar is not None:
            bar.update()

    try:
        try:
            result = render.render_frames(held, job.out, scene=scene, paths=images, overwrite=job.overwrite,
                                          on_frame=on_frame, **job.render.keywords())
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


def _frames(scene: Any, job: _Job) -> Iterator[Any]:
    if job.frames is None:
        yield scene.static(job.static_frame)
    else:
        yield from scene.frames(*job.frames)


def _summary(scene: Any, records: list[dict[str, Any]], static: bool, writing: float, wall: float) -> dict[str, Any]:
    """The run's totals (Scene.summary; for a static deformation, its one frame), writing and wall time."""
    if static:
        stats = records[0]["stats"]
        reason = stats.get("skipped")
        summary = {key: stats.get(key, 0) for key in ("solves", "factorizations", "substeps")}
        summary.update(frames=1, skipped={reason: 1} if reason else {}, time=dict(stats.get("time", {})))
    else:
        summary = dict(scene.summary())
    summary["time"] = {**dict(summary.get("time", {})), "writing": writing}
    summary["wall"] = wall
    return summary


def _files_of(targets: list[Path], suffix: str) -> str:
    names = [t.with_suffix("." + suffix).name for t in targets]
    return names[0] if len(names) == 1 else f"{names[0]} ... {names[-1]}"


def _summary_text(job: _Job, targets: list[Path], summary: dict[str, Any]) -> str:
    where = str(job.out)
    files = targets[0].name if len(targets) == 1 else f"{targets[0].name} ... {targets[-1].name}"
    count = len(targets)
    lines = [f"wrote {count} {'frame' if count == 1 else 'frames'} to {where}{os.sep} ({files})"]
    skipped = summary.get("skipped") or {}
    n_skipped = sum(int(v) for v in skipped.values()) if isinstance(skipped, dict) else int(skipped or 0)
    reasons = ", ".join(f"{v} {k}" for k, v in skipped.items()) if isinstance(skipped, dict) else ""
    lines.append(
        f"  frames {summary.get('frames', count)}: {n_skipped} needed no solve" + (f" ({reasons})" if reasons else "")
    )
    lines.append(
        f"  solves {summary.get('solves', 0)}, factorizations {summary.get('factorizations', 0)}, "
        f"substeps {summary.get('substeps', 0)}"
    )
    render = summary.get("render")
    if render is not None:
        movie = f"; movie {render['movie']}" if render["movie"] else ""
        lines.append(f"  images {render['images']} ({_files_of(targets, 'png')}): {render['rendered']} rendered, "
                     f"{render['copied']} copied (unchanged){movie}")
    stages = ", ".join(f"{k} {float(v):.2f}" for k, v in summary["time"].items())
    lines.append(f"  time {summary['wall']:.2f} s: {stages}")
    return "\n".join(lines)


def _plain_stats(stats: dict[str, Any]) -> dict[str, Any]:
    """A frame's stats for JSON: the proxy grids in use become their shape, spacing, active nodes."""
    out = dict(stats)
    if "grids" in out:
        out["grids"] = [
            {"shape": [int(x) for x in getattr(g, "shape", ())], "spacing": float(getattr(g, "h", math.nan)),
             "active": int(g.active.sum()) if hasattr(g, "active") else None, "projection": getattr(g, "method", None)}
            for g in out["grids"]
        ]
    return out


def _plain(value: Any) -> Any:
    """json's default: numpy scalars and arrays, paths."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def _write_json(path: Path, report: dict[str, Any]) -> None:
    from ._atomic import write_atomic as _write_atomic

    text = json.dumps(report, indent=2, default=_plain, allow_nan=False) + "\n"
    try:
        _write_atomic(path, lambda fh: fh.write(text.encode("utf-8")))
    except OSError as err:
        raise CommandError(f"{path}: cannot write: {err.strerror or err}") from None


# ----------------------------------------------------------------------------------------------
# entry point


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``proxygrid`` command line; return the exit status (0, 2 or 130)."""
    parser = build_parser()
    try:
        try:
            args = parser.parse_args(_glue_negative_values(sys.argv[1:] if argv is None else argv))
        except SystemExit as exit_:  # --help
            return int(exit_.code or 0)
        if args.version:
            from importlib.metadata import version

            print(f"{PROG} {version('proxygrid')}")
            return EXIT_OK
        if args.command is None:
            raise CommandError("COMMAND: required: run, deform or demo (see proxygrid --help)")
        return args.handler(args)
    except (CommandError, ProxygridError) as err:
        print(f"{PROG}: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as err:
        # the solver's and the transfer's own checks (SolverError, TransferError) are bad input too;
        # any other ValueError is a bug and keeps its traceback
        if type(err).__module__.split(".")[0] not in ("solver", "transfer"):
            raise
        print(f"{PROG}: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        where = err.filename or "output"
        print(f"{PROG}: error: {where}: {err.strerror or err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
