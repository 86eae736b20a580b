"""The ``proxygrid`` command line: run a scene file, deform a mesh, run the demo.

::

    proxygrid run SCENE.toml [--out DIR] [--frames A:B] [--format obj|ply|usd|pc2] [--json FILE|-] [--overwrite]
    proxygrid deform MESH --center X,Y,Z --direction X,Y,Z --magnitude M --force-radius r
                          --deform-radius R [--kind sphere|line|radial] [--end X,Y,Z]
                          [--frames A:B | --static] --out DIR [material and scene options]
    proxygrid demo [--out DIR]
    proxygrid sweep SCENE.toml --set KEY=VALUES ... [--workers N | --scheduler tcp://HOST:PORT] [run's options]
    proxygrid render DIR [--workers N | --scheduler tcp://HOST:PORT] [render options]
    proxygrid view MESH [SCENE.toml] [--save FILE.toml]

Frames go to ``DIR/<mesh name>.0001.obj`` (the frame number zero-padded to 4 digits), a static
deformation to ``DIR/<mesh name>.static.obj``; each file is written atomically. Exit status: 0 on
success, 2 on bad input (one line on stderr, ``proxygrid: error: <file or option>: <problem>``),
130 when interrupted (frames already written stay, no partial file is left).

This module builds the parser and runs a command; the commands are in `proxygrid.cli_commands`,
option values in `proxygrid.cli_options`, writing frames in `proxygrid.cli_job`, rendering in
`proxygrid.cli_render` and the progress, summary and JSON in `proxygrid.cli_report`. Importing it
loads only what ``import proxygrid`` loads (numpy, scipy); meshes, trimesh and the progress bar are
imported by the commands that need them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ._errors import ProxygridError
from .budget import MANY_SUBSTEPS
from .cli_commands import DEMO_OUT, cmd_demo, cmd_deform, cmd_run
from .cli_render import glue_axis_values
from .cli_view import UP_HELP, add_view
from .cli_sweep import add_render, add_sweep
from .cli_options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    PROG,
    CommandError,
    OptionParser,
    camera,
    frame_range,
    glue_negative_values,
    integer,
    number,
    or_list,
    overlays,
    size,
    vector,
)
from .registry import (
    DEFAULT_DT,
    DEFAULT_RHO_INF,
    DEFAULT_SCHEME,
    SCHEME_NAMES,
    DEFAULT_FORCE_KIND,
    DEFAULT_OUTPUT_FORMAT,
    OUTPUT_FORMATS,
    DEFAULT_PROJECTION,
    DEFAULT_REGION,
    FORCE_KINDS,
    PROJECTIONS,
    REGIONS,
    kinds_with,
    projection_names,
)
from .render_options import COLORINGS, FRAMINGS, SPHERE_STYLES, UP_CHOICES
from .scenefile import FORMATS

__all__ = ["CommandError", "build_parser", "main"]

_FORMATTER = argparse.HelpFormatter
#: The material flags and their help.
_MATERIAL_HELP = (
    ("b", "stiffness along u (> 0; default 1)"), ("c", "mixed stiffness (default 2)"),
    ("d", "stiffness along v (> 0; default 1)"), ("density", "mass per unit area (default 1)"),
    ("damping", "viscous damping (default 0)"), ("su0", "edge slope toward -u (default 0)"),
    ("su1", "edge slope toward +u (default 0)"), ("sv0", "edge slope toward -v (default 0)"),
    ("sv1", "edge slope toward +v (default 0)"),
    ("yield-limit", "plasticity (--frames): the displacement, a fraction of the deform radius, "
                    "below which the body stays elastic (default 0)"),
    ("creep", "plasticity (--frames): how fast per second the displacement beyond the yield "
              "becomes permanent (default 0: purely elastic)"),
)


def _choices_help(entries: dict, names: Sequence[str], default: str) -> str:
    """'a: summary; b: summary' for registry entries, the default marked."""
    def one(name: str) -> str:
        summary = entries[name].summary
        return f"{name}: {summary}" + ("" if name != default or "default" in summary else " (the default)")

    return "; ".join(one(name) for name in names)


def _output_options(parser: argparse.ArgumentParser, *, out_help: str) -> None:
    group = parser.add_argument_group("output")
    group.add_argument("--out", type=Path, metavar="DIR", help=out_help)
    group.add_argument("--format", choices=FORMATS, help="how the frames are written - " + _choices_help(
        OUTPUT_FORMATS, FORMATS, DEFAULT_OUTPUT_FORMAT))
    group.add_argument("--json", type=Path, metavar="FILE",
                       help="write the per-frame stats and the summary as JSON (- : to stdout)")
    group.add_argument("--overwrite", action="store_true", help="replace existing frame files (and FILE)")
    group.add_argument("-q", "--quiet", action="store_true",
                       help="no progress (bar on a terminal, lines otherwise) and no summary")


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
    group.add_argument("--size", type=size, metavar="WxH", help="image size in pixels (default 1280x720)")
    group.add_argument("--background", metavar="COLOR", help="background color, a name or #rrggbb (default white)")
    group.add_argument("--camera", type=camera, metavar="VIEW",
                       help="auto (default: from the side the force pushes from), iso, front, back, left, right, "
                            "top, bottom, or px,py,pz:fx,fy,fz:ux,uy,uz (position:focal point:up)")
    which = group.add_mutually_exclusive_group()
    which.add_argument("--overlays", type=overlays, metavar="LIST",
                       help="what to draw over the mesh: some of spheres,arrow,grid (default spheres,arrow)")
    which.add_argument("--no-overlays", dest="overlays", action="store_const", const=(),
                       help="draw the mesh only")
    group.add_argument("--sphere-style", choices=SPHERE_STYLES,
                       help=f"how the force and deformation spheres are drawn (default {SPHERE_STYLES[0]})")
    _picture_options(group)


def _picture_options(group: argparse._ArgumentGroup) -> None:
    """The model's up axis, the framing and the coloring (issue 18)."""
    group.add_argument("--up", choices=UP_CHOICES, metavar="AXIS", help=UP_HELP)
    group.add_argument("--view", choices=FRAMINGS,
                       help="fit: the whole model (default); region: a close-up of the deformation regions")
    group.add_argument("--color", choices=COLORINGS,
                       help="displacement: colored by displacement with a scalar bar (default); none: one "
                            "plain color, the shape shown by its shading")


def _force_options(deform: argparse.ArgumentParser) -> None:
    segment, free = kinds_with(needs_end=True), kinds_with(uses_direction=False)
    force = deform.add_argument_group(f"force (--direction required but for {or_list(free, '--kind ')}, --end for "
                                      f"{or_list(segment, '--kind ')} only; the rest required)")
    force.add_argument("--center", type=vector, required=True, metavar="X,Y,Z",
                       help=f"where the force acts (a {or_list(segment)} force: the segment's first end)")
    force.add_argument("--direction", type=vector, metavar="X,Y,Z",
                       help=f"direction the surface is pushed (normalized); a {or_list(free)} force needs none")
    force.add_argument("--magnitude", type=number, required=True, metavar="M",
                       help="pressure on the loaded area; negative pulls")
    force.add_argument("--force-radius", type=number, required=True, metavar="r", help="radius of the loaded area")
    force.add_argument("--deform-radius", type=number, required=True, metavar="R",
                       help="radius of the region that moves")
    force.add_argument("--kind", choices=tuple(FORCE_KINDS),
                       help=_choices_help(FORCE_KINDS, tuple(FORCE_KINDS), DEFAULT_FORCE_KIND))
    force.add_argument("--end", type=vector, metavar="X,Y,Z",
                       help=f"the segment's second end ({or_list(segment, '--kind ')})")


def _scene_options(deform: argparse.ArgumentParser) -> None:
    material = deform.add_argument_group("material (default: an isotropic plate b=1, c=2, d=1)")
    for name, text in _MATERIAL_HELP:
        material.add_argument(f"--{name}", type=number, metavar="X", help=text)
    scene = deform.add_argument_group("time and grid")
    scene.add_argument("--fps", type=number, help="frames per second (default 24)")
    scene.add_argument("--dt", type=number, metavar="S",
                       help=f"largest substep in seconds (default 1/{round(1 / DEFAULT_DT)}); a frame is "
                            "ceil((1/fps)/dt) equal substeps")
    scene.add_argument("--start-frame", type=integer, metavar="N", help="the frame showing the rest mesh (default 1)")
    scene.add_argument("--scheme", choices=SCHEME_NAMES,
                       help=f"time scheme (default {DEFAULT_SCHEME}: second order, damps only the grid's "
                            "stiffest modes; euler: first order, damps every wobble; newmark: second order, "
                            "no damping)")
    scene.add_argument("--rho-inf", type=number, metavar="R",
                       help=f"{DEFAULT_SCHEME} only, in [0, 1] (default {DEFAULT_RHO_INF}): what a substep keeps "
                            "of the grid's stiffest, grid-scale jitter; 1 keeps it all (newmark), 0 removes it "
                            "at once; the slow wobble you animate is kept either way")
    scene.add_argument("--resolution", type=integer, metavar="N", help="proxy-grid nodes per side (default 33)")
    scene.add_argument("--spacing", type=number, metavar="H", help="proxy-grid spacing instead of --resolution")
    scene.add_argument("--projection", choices=projection_names(),
                       help="(u,v) flattening - " + _choices_help(PROJECTIONS, projection_names(), DEFAULT_PROJECTION))
    scene.add_argument("--region", choices=tuple(REGIONS),
                       help="region that moves - " + _choices_help(REGIONS, tuple(REGIONS), DEFAULT_REGION))
    scene.add_argument("--u-axis", type=vector, metavar="X,Y,Z", help="3D direction the grid's u follows")


def _limit_options(parser: argparse.ArgumentParser) -> None:
    """Limits on what a run may take (proxygrid.budget)."""
    group = parser.add_argument_group("limits")
    group.add_argument("--max-substeps", type=integer, metavar="N",
                       help="refuse a dt that needs more than N substeps a frame (a scene file's max_substeps; "
                            f"above {MANY_SUBSTEPS} a frame a run warns before it starts)")


def _add_run(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser(
        "run", help="run a TOML scene file and write its frames", formatter_class=_FORMATTER,
        description="Run a TOML scene file (see the README, 'Scene files') and write its frames to "
                    "DIR/<mesh name>.0001.obj, ...", allow_abbrev=False)
    run.add_argument("scene", type=Path, metavar="SCENE.toml", help="the scene file")
    _run_options(run)
    _limit_options(run)
    run.set_defaults(handler=cmd_run)


def _run_options(parser: argparse.ArgumentParser) -> None:
    """``run``'s frames, output and render options (``sweep`` takes the same, per case)."""
    parser.add_argument("--frames", type=frame_range, metavar="A:B",
                        help="frames to write, both included (default: the file's frames)")
    _output_options(parser, out_help="output folder, created if missing (default: the file's [output] dir)")
    _render_options(parser)


def _add_deform(commands: argparse._SubParsersAction) -> None:
    deform = commands.add_parser(
        "deform", help="push one force into a mesh: a static dent or frames in time",
        formatter_class=_FORMATTER, allow_abbrev=False,
        description="Deform MESH by one force. --static (the default) writes the equilibrium to "
                    "DIR/<mesh name>.static.obj; --frames A:B writes the motion in time to "
                    "DIR/<mesh name>.0001.obj, ... Vectors are X,Y,Z (write --center=-1,0,0 or "
                    "--center -1,0,0).")
    deform.add_argument("mesh", type=Path, metavar="MESH", help="the mesh file (.obj or .ply); never written")
    _force_options(deform)
    when = deform.add_mutually_exclusive_group()
    when.add_argument("--frames", type=frame_range, metavar="A:B", help="write frames A to B (both included)")
    when.add_argument("--static", action="store_true", help="write the static equilibrium (the default)")
    _scene_options(deform)
    _output_options(deform, out_help="output folder, created if missing (required)")
    _render_options(deform)
    _limit_options(deform)
    deform.set_defaults(handler=cmd_deform)


def _add_demo(commands: argparse._SubParsersAction) -> None:
    demo = commands.add_parser(
        "demo", help="run the demo scene (data/demo.toml)", formatter_class=_FORMATTER, allow_abbrev=False,
        description="Run the demo scene data/demo.toml: a force that ramps up, slides across a wavy "
                    "sheet and lets go. Writes its frames to DIR (default ./proxygrid-demo).")
    demo.add_argument("--frames", type=frame_range, metavar="A:B", help="frames to write (default 1:60)")
    _output_options(demo, out_help=f"output folder (default ./{DEMO_OUT})")
    _render_options(demo, demo=True)
    demo.set_defaults(handler=cmd_demo)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``proxygrid`` command."""
    parser = OptionParser(
        prog=PROG,
        description="Elastic deformation of triangle meshes on a virtual (u,v) proxy grid.",
        epilog="Exit status: 0 success, 1 some sweep case failed, 2 bad input (one line on stderr), "
               "130 interrupted.\n"
               "Run 'proxygrid COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OptionParser)
    _add_run(commands)
    _add_deform(commands)
    _add_demo(commands)
    add_sweep(commands, _run_options, _FORMATTER)
    add_render(commands, _render_options, _FORMATTER)
    add_view(commands)
    return parser


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``proxygrid`` command line; return the exit status (0, 2 or 130)."""
    parser = build_parser()
    try:
        try:
            args = parser.parse_args(glue_negative_values(glue_axis_values(sys.argv[1:] if argv is None else argv)))
        except SystemExit as exit_:  # --help
            return int(exit_.code or 0)
        if args.version:
            from importlib.metadata import version

            print(f"{PROG} {version('proxygrid')}")
            return EXIT_OK
        if args.command is None:
            raise CommandError("COMMAND: required: run, deform, demo, sweep, render or view (see proxygrid --help)")
        return args.handler(args)
    except (CommandError, ProxygridError) as err:
        return _error(" ".join(str(err).split()))
    except ValueError as err:
        # the solver's and the transfer's own checks (SolverError, TransferError) are bad input too;
        # any other ValueError is a bug and keeps its traceback
        if type(err).__module__.split(".")[0] not in ("solver", "transfer"):
            raise
        return _error(" ".join(str(err).split()))
    except MemoryError as err:
        # what no estimate caught (the estimates refuse with a ProxygridMemoryError above)
        return _error(f"out of memory: {' '.join(str(err).split()) or 'MemoryError'}")
    except OSError as err:
        return _error(f"{err.filename or 'output'}: {err.strerror or err}")
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
