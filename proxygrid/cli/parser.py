"""The ``proxygrid`` command's argument parser: every command's options (run, deform, demo, sweep,
render, view), with no command's code; `proxygrid.cli.main` runs the parsed command."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from ..budget import MANY_SUBSTEPS
from ..registry import (
    DEFAULT_DT,
    DEFAULT_FORCE_KIND,
    DEFAULT_OUTPUT_FORMAT,
    DEFAULT_PROJECTION,
    DEFAULT_REGION,
    DEFAULT_RHO_INF,
    DEFAULT_SCHEME,
    FORCE_KINDS,
    OUTPUT_FORMATS,
    PROJECTIONS,
    REGIONS,
    SCHEME_NAMES,
    kinds_with,
    projection_names,
)
from ..render.options import COLORINGS, FRAMINGS, SPHERE_STYLES, UP_CHOICES
from ..scene.scenefile import FORMATS
from .commands import DEMO_OUT
from .options import PROG, OptionParser, camera, frame_range, integer, number, or_list, overlays, size, vector

__all__ = ["build_parser"]

_FORMATTER = argparse.HelpFormatter
#: The help of --up (view, and the render options of run, deform and demo).
UP_HELP = ("the model's up axis: x, y, z, -x, -y or -z (default: y; z for a model 1.5 times taller along z than "
           "along y; the thin axis of a flat model)")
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


def _subcommand(commands: argparse._SubParsersAction, name: str, *, help: str, description: str,
                formatter: type[argparse.HelpFormatter] = _FORMATTER) -> argparse.ArgumentParser:
    """A subcommand's parser: its one-line help, its description, no abbreviated options."""
    return commands.add_parser(name, help=help, description=description, formatter_class=formatter,
                               allow_abbrev=False)


def _add_run(run: argparse.ArgumentParser) -> None:
    run.add_argument("scene", type=Path, metavar="SCENE.toml", help="the scene file")
    _run_options(run)
    _limit_options(run)


def _run_options(parser: argparse.ArgumentParser) -> None:
    """``run``'s frames, output and render options (``sweep`` takes the same, per case)."""
    parser.add_argument("--frames", type=frame_range, metavar="A:B",
                        help="frames to write, both included (default: the file's frames)")
    _output_options(parser, out_help="output folder, created if missing (default: the file's [output] dir)")
    _render_options(parser)


def _add_deform(deform: argparse.ArgumentParser) -> None:
    deform.add_argument("mesh", type=Path, metavar="MESH", help="the mesh file (.obj or .ply); never written")
    _force_options(deform)
    when = deform.add_mutually_exclusive_group()
    when.add_argument("--frames", type=frame_range, metavar="A:B", help="write frames A to B (both included)")
    when.add_argument("--static", action="store_true", help="write the static equilibrium (the default)")
    _scene_options(deform)
    _output_options(deform, out_help="output folder, created if missing (required)")
    _render_options(deform)
    _limit_options(deform)


def _add_demo(demo: argparse.ArgumentParser) -> None:
    demo.add_argument("--frames", type=frame_range, metavar="A:B", help="frames to write (default 1:60)")
    _output_options(demo, out_help=f"output folder (default ./{DEMO_OUT})")
    _render_options(demo, demo=True)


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
    for name, add, summary, description, formatter in _SUBCOMMANDS:
        add(_subcommand(commands, name, help=summary, description=description, formatter=formatter))
    return parser


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("where it runs (Dask; needs the dask extra: pip install -e \".[dask]\")")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--workers", type=integer, metavar="N",
                       help="start a local Dask cluster of N worker processes (default: the number of cores; "
                            "0: in this process, one after another, without Dask)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="use a running Dask cluster (dask scheduler / dask worker; the workers need "
                            "proxygrid installed and the files at the same paths)")


def _add_sweep(sweep: argparse.ArgumentParser) -> None:
    """The ``sweep`` parser: ``run``'s options, --set and where it runs."""
    sweep.add_argument("scene", type=Path, metavar="SCENE.toml", help="the scene file")
    sweep.add_argument("--set", action="append", metavar="KEY=VALUES", default=[],
                       help="a scene key and its values: v1,v2,... or start:stop:count, e.g. material.b=0.5,1,2 "
                            "or force[0].magnitude=10:40:4 (force[i] counts from 0); repeat for more keys")
    _run_options(sweep)
    _cluster_options(sweep)


def _add_render(render: argparse.ArgumentParser) -> None:
    """The ``render`` parser: the render options of ``run`` and where it runs."""
    render.add_argument("folder", type=Path, metavar="DIR", help="a run's output folder")
    render.add_argument("--name", metavar="MESH", help="the mesh name of the run, when DIR holds several runs")
    render.add_argument("--overwrite", action="store_true", help="replace existing images")
    render.add_argument("-q", "--quiet", action="store_true", help="no progress lines and no summary")
    _render_options(render)
    _cluster_options(render)


def _add_view(view: argparse.ArgumentParser) -> None:
    """The ``view`` subcommand's parser."""
    view.add_argument("mesh", type=Path, metavar="MESH", help="the mesh file (.obj or .ply); never written")
    view.add_argument("scene", type=Path, nargs="?", metavar="SCENE.toml",
                      help="a scene file: its material, forces, frames, grid and [render] settings")
    view.add_argument("--save", type=Path, metavar="FILE.toml",
                      help="write the scene with the placed forces to FILE.toml after every pick (proxygrid run "
                           "runs it)")
    view.add_argument("--overwrite", action="store_true", help="replace an existing --save file")
    view.add_argument("--size", type=size, metavar="WxH", help="window size in pixels (default 1024x768)")
    view.add_argument("--up", choices=UP_CHOICES, metavar="AXIS", help=UP_HELP)


#: Every subcommand: its name, the builder of its options, its one-line help, its description and its
#: help formatter, in the order ``proxygrid --help`` lists them.
_SUBCOMMANDS = (
    ("run", _add_run, "run a TOML scene file and write its frames",
     "Run a TOML scene file (see the README, 'Scene files') and write its frames to DIR/<mesh name>.0001.obj, ...",
     _FORMATTER),
    ("deform", _add_deform, "push one force into a mesh: a static dent or frames in time",
     "Deform MESH by one force. --static (the default) writes the equilibrium to DIR/<mesh name>.static.obj; "
     "--frames A:B writes the motion in time to DIR/<mesh name>.0001.obj, ... Vectors are X,Y,Z (write "
     "--center=-1,0,0 or --center -1,0,0).", _FORMATTER),
    ("demo", _add_demo, "run the demo scene (data/demo.toml)",
     "Run the demo scene data/demo.toml: a force that ramps up, slides across a wavy sheet and lets go. Writes "
     "its frames to DIR (default ./proxygrid-demo).", _FORMATTER),
    ("sweep", _add_sweep, "run a scene file for every combination of parameter values, in parallel (Dask)",
     "Run SCENE.toml once per case, the cartesian product of the --set values (and of the file's [sweep] table): "
     "case k goes to DIR/case-000k/ as 'proxygrid run' writes it, and DIR/sweep.csv gets a row per case with its "
     "values and figures.", _FORMATTER),
    ("render", _add_render, "render the frames a finished run wrote (as --render), in parallel (Dask)",
     "Render the frames of the run in DIR (read from its run record, DIR/<mesh name>.run.json) to "
     "DIR/<mesh name>.0001.png, ... with the camera and options --render would use; render options given here "
     "replace the run's.", _FORMATTER),
    ("view", _add_view, "an interactive window: play a scene, click on the surface to place a force",
     "Open MESH (and the scene of SCENE.toml, with MESH as its mesh) in an interactive window. Space plays or "
     "pauses, the left and right arrow keys step a frame; a click on the surface moves the current force there "
     "(shift+click adds a force) and prints its [[force]] block. Needs a display.", argparse.HelpFormatter),
)
