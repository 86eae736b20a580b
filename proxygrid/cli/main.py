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

This module builds the parser and runs a command; the commands are in `proxygrid.cli.commands`,
option values in `proxygrid.cli.options`, writing frames in `proxygrid.cli.job`, rendering in
`proxygrid.cli.render` and the progress, summary and JSON in `proxygrid.cli.report`. Importing it
loads only what ``import proxygrid`` loads (numpy, scipy); meshes, trimesh and the progress bar are
imported by the commands that need them.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .._errors import ProxygridError
from .commands import cmd_demo, cmd_deform, cmd_run
from .options import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, PROG, CommandError, glue_negative_values
from .parser import build_parser
from .render import glue_axis_values
from .sweep import cmd_render, cmd_sweep
from .view import cmd_view

__all__ = ["main"]

#: Each command's code, by the name the parser gives it (``args.command``).
COMMANDS = {"run": cmd_run, "deform": cmd_deform, "demo": cmd_demo, "sweep": cmd_sweep, "render": cmd_render,
            "view": cmd_view}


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
        return COMMANDS[args.command](args)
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
