"""The command ``proxygrid view MESH [SCENE.toml]``: the interactive window of `proxygrid.render.view`.

Its inputs are checked first (the mesh exists, the scene file reads, ``--save`` may be written),
then whether a window can open: where no display exists it says so in one line (exit status 2).
pyvista is imported only once the window opens.
"""

from __future__ import annotations

import argparse

from .options import EXIT_OK, CommandError

__all__ = ["cmd_view"]


def _check_inputs(args: argparse.Namespace) -> None:
    from ..scene.scenefile import read_scene_file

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
    from ..render.view import Viewer, display_problem

    problem = display_problem()
    if problem is not None:
        raise CommandError(f"view: {problem}")
    viewer = Viewer(args.mesh, args.scene, size=args.size or (1024, 768), up=args.up, save=args.save)
    viewer.show()
    return EXIT_OK
