"""The command ``proxygrid view MESH [SCENE.toml]``: the interactive window of `proxygrid.view`.

Its inputs are checked first (the mesh exists, the scene file reads, ``--save`` may be written),
then whether a window can open: where no display exists it says so in one line (exit status 2).
pyvista is imported only once the window opens.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_options import EXIT_OK, CommandError, size
from .render_options import UP_CHOICES

__all__ = ["UP_HELP", "add_view", "cmd_view"]

#: The help of --up (view, and the render options of run, deform and demo).
UP_HELP = ("the model's up axis: x, y, z, -x, -y or -z (default: y; z for a model 1.5 times taller along z than "
           "along y; the thin axis of a flat model)")


def add_view(commands: argparse._SubParsersAction) -> None:
    """The ``view`` subcommand's parser."""
    view = commands.add_parser(
        "view", help="an interactive window: play a scene, click on the surface to place a force",
        formatter_class=argparse.HelpFormatter, allow_abbrev=False,
        description="Open MESH (and the scene of SCENE.toml, with MESH as its mesh) in an interactive window. "
                    "Space plays or pauses, the left and right arrow keys step a frame; a click on the surface "
                    "moves the current force there (shift+click adds a force) and prints its [[force]] block. "
                    "Needs a display.")
    view.add_argument("mesh", type=Path, metavar="MESH", help="the mesh file (.obj or .ply); never written")
    view.add_argument("scene", type=Path, nargs="?", metavar="SCENE.toml",
                      help="a scene file: its material, forces, frames, grid and [render] settings")
    view.add_argument("--save", type=Path, metavar="FILE.toml",
                      help="write the scene with the placed forces to FILE.toml after every pick (proxygrid run "
                           "runs it)")
    view.add_argument("--overwrite", action="store_true", help="replace an existing --save file")
    view.add_argument("--size", type=size, metavar="WxH", help="window size in pixels (default 1024x768)")
    view.add_argument("--up", choices=UP_CHOICES, metavar="AXIS", help=UP_HELP)
    view.set_defaults(handler=cmd_view)


def _check_inputs(args: argparse.Namespace) -> None:
    from .scenefile import read_scene_file

    if not args.mesh.exists():
        raise CommandError(f"{args.mesh}: no such file")
    if args.mesh.is_dir():
        raise CommandError(f"{args.mesh}: is a directory, not a mesh file")
    if args.scene is not None:
        read_scene_file(args.scene)
    save = args.save
    if save is None:
        return
    if save.suffix.lower() != ".toml":
        raise CommandError(f"--save: {save}: a scene file ends in .toml")
    inputs = [args.mesh] + ([args.scene] if args.scene is not None else [])
    if any(save.resolve() == p.resolve() for p in inputs):
        raise CommandError(f"--save: {save}: is an input file; save to another file")
    if save.is_dir():
        raise CommandError(f"--save: {save}: is a folder")
    if save.exists() and not args.overwrite:
        raise CommandError(f"--save: {save}: exists (pass --overwrite to replace it)")
    if not save.parent.is_dir():
        raise CommandError(f"--save: {save.parent}: no such folder")


def cmd_view(args: argparse.Namespace) -> int:
    """``proxygrid view MESH [SCENE.toml]``."""
    _check_inputs(args)
    from .view import Viewer, display_problem

    problem = display_problem()
    if problem is not None:
        raise CommandError(f"view: {problem}")
    viewer = Viewer(args.mesh, args.scene, size=args.size or (1024, 768), up=args.up, save=args.save)
    viewer.show()
    return EXIT_OK
