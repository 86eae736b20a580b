"""The commands ``run``, ``demo`` and ``deform``: each checks its options and hands a `Job` to run.

Force kinds and regions, and what each needs, are read from `proxygrid.registry`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .._errors import ProxygridError
from .._validate import first_unfit_force
from .job import Job, execute
from .options import EXIT_OK, CommandError, as_flags, one_flag, or_list
from ..registry import DEFAULT_FORCE_KIND, DEFAULT_OUTPUT_FORMAT, DEFAULT_REGION, FORCE_KINDS, REGIONS, kinds_with

#: Where ``proxygrid demo`` finds its scene: the project's data/ folder (an editable install).
DEMO_SCENE = Path(__file__).resolve().parents[2] / "data" / "demo.toml"
DEMO_OUT = Path("proxygrid-demo")
#: The Scene keywords ``deform`` takes from its flags of the same names.
SCENE_OPTIONS = ("fps", "dt", "start_frame", "scheme", "rho_inf", "resolution", "spacing", "projection", "region",
                 "u_axis", "max_substeps")


def cmd_run(args: argparse.Namespace) -> int:
    """``proxygrid run SCENE.toml``."""
    from ..scene.scenefile import build_scene, read_scene_file

    spec = read_scene_file(args.scene)
    frames = args.frames or spec.frames
    if frames is None:
        raise CommandError(f"--frames: {args.scene} sets no frames = [first, last]; pass --frames A:B")
    if getattr(args, "max_substeps", None) is not None:
        spec.options["max_substeps"] = args.max_substeps
    out = args.out if args.out is not None else spec.output.dir
    if out is None:
        raise CommandError(f"--out: required ({args.scene} has no [output] dir)")
    return execute(Job(
        build=lambda: build_scene(spec), mesh=spec.mesh, frames=frames, static_frame=frames[0], out=out,
        format=args.format or spec.output.format, json=args.json, overwrite=args.overwrite, quiet=args.quiet,
        command="run", scene_file=args.scene, render=_render_request(args, spec.render), movie=args.movie,
        look=_render_values(args, spec.render)))


def cmd_demo(args: argparse.Namespace) -> int:
    """``proxygrid demo``: ``run`` on data/demo.toml."""
    if not DEMO_SCENE.is_file():
        raise CommandError(f"{DEMO_SCENE}: not found; proxygrid demo runs from the project checkout "
                           "(python -m pip install -e .)")
    args.scene = DEMO_SCENE
    if args.out is None:
        args.out = DEMO_OUT
    status = cmd_run(args)
    if status == EXIT_OK and not args.quiet:
        print(f"demo frames are in {args.out.resolve()}", file=sys.stderr if str(args.json) == "-" else sys.stdout)
    return status


def _check_force_flags(args: argparse.Namespace, kind: str) -> None:
    """What the force kind needs and does not take (--direction, --end, --region), and --creep."""
    what = FORCE_KINDS[kind]
    segments = or_list(kinds_with(needs_end=True))
    if args.direction is None and what.uses_direction:
        raise CommandError(f"--direction: required for a {kind} force (only "
                           f"{or_list(kinds_with(uses_direction=False), '--kind ')} pushes along the "
                           "surface's normal without one)")
    if what.needs_end and args.end is None:
        raise CommandError(f"--end: required for --kind {kind} (the segment's second end, X,Y,Z)")
    region = args.region or DEFAULT_REGION
    if first_unfit_force([kind], region) is not None:
        fit = or_list((n for n, r in REGIONS.items() if r.segments), "--region ")
        raise CommandError(f"--region: {region} is the thesis's square around a point; a {kind} force needs {fit}")
    if not what.needs_end and args.end is not None:
        raise CommandError(f"--end: only a {segments} force has an end "
                           f"(pass {or_list(kinds_with(needs_end=True), '--kind ')}; this force's kind is {kind})")
    if args.frames is None and args.creep:
        raise CommandError("--creep: plastic flow takes time; pass --frames A:B (a static deformation is elastic)")


def cmd_deform(args: argparse.Namespace) -> int:
    """``proxygrid deform MESH``: one force, a static dent or frames in time."""
    from ..model import MATERIAL_FIELDS, Force, Material

    if args.out is None:
        raise CommandError("--out: required (the folder the frames go to)")
    mesh = args.mesh
    if not mesh.exists():
        raise CommandError(f"{mesh}: no such file")
    if mesh.is_dir():
        raise CommandError(f"{mesh}: is a directory, not a mesh file")
    kind = args.kind or DEFAULT_FORCE_KIND
    _check_force_flags(args, kind)
    material_values = {name: getattr(args, name) for name in MATERIAL_FIELDS}
    try:
        material = Material(**{k: v for k, v in material_values.items() if v is not None})
        force = Force(center=args.center, direction=args.direction, magnitude=args.magnitude,
                      force_radius=args.force_radius, deform_radius=args.deform_radius, kind=kind, end=args.end)
    except ProxygridError as err:
        raise CommandError(as_flags(str(err))) from None
    options = {name: getattr(args, name) for name in SCENE_OPTIONS}
    options = {k: v for k, v in options.items() if v is not None}

    def build() -> Any:
        from ..scene.scene import Scene

        try:
            return Scene(mesh, material=material, forces=[force], **options)
        except ProxygridError as err:
            raise CommandError(as_flags(str(err))) from None

    start = options.get("start_frame", 1)
    return execute(Job(
        build=build, mesh=mesh, frames=args.frames, static_frame=start, out=args.out,
        format=args.format or DEFAULT_OUTPUT_FORMAT, json=args.json, overwrite=args.overwrite, quiet=args.quiet,
        command="deform", render=_render_request(args, {}), movie=args.movie,
        look=_render_values(args, {})))


def _render_values(args: argparse.Namespace, from_file: dict[str, Any]) -> dict[str, Any]:
    """The RenderOptions keywords a command asks for: the scene file's [render], then the flags."""
    flags = {"size": args.size, "background": args.background, "camera": args.camera, "overlays": args.overlays,
             "sphere_style": args.sphere_style, "up": args.up, "view": args.view, "color": args.color}
    return {**from_file, **{k: v for k, v in flags.items() if v is not None}}


def _render_request(args: argparse.Namespace, from_file: dict[str, Any]) -> Any:
    """The RenderOptions of a command (the scene file's [render], then the flags), or None: no render."""
    if args.movie is not None:
        from .render import check_movie_name

        check_movie_name(args.movie)
        if args.movie.is_dir():
            raise CommandError(f"--movie: {args.movie}: is a folder")
    if not (args.render or args.movie is not None):
        return None
    from ..render.options import RenderOptions

    try:
        return RenderOptions(**_render_values(args, from_file)).checked()
    except ProxygridError as err:
        raise CommandError(f"--{one_flag(str(err))}") from None
