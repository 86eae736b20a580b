"""The command line's option values and its one-line errors.

Each value type turns an option's text into its value or raises `argparse.ArgumentTypeError` with
the problem; `OptionParser` turns argparse's errors into a `CommandError` '<option>: <problem>';
`as_flags` words a library message with the flags that set its names.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Iterable, Sequence
from typing import Any

from .._errors import ProxygridError

PROG = "proxygrid"
#: Exit statuses.
EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130

#: Python names in library messages -> the flags that set them.
FLAGS = {
    **{name: f"--{name}" for name in ("b", "c", "d", "density", "damping", "su0", "su1", "sv0", "sv1")},
    **{name: f"--{name.replace('_', '-')}" for name in (
        "center", "direction", "magnitude", "force_radius", "deform_radius", "kind", "end", "yield_limit",
        "creep", "fps", "dt", "start_frame", "scheme", "rho_inf", "resolution", "spacing", "projection", "region",
        "u_axis")},
    **{"max_substeps": "--max-substeps"},  # limits (proxygrid.budget)
}
#: Options that take a value, whose value may start with '-' (a negative number or vector).
_VALUE_OPTIONS = frozenset([*FLAGS.values(), "--frames", "--camera"])
_NEGATIVE_VALUE = re.compile(r"-\s*(\d|\.\d)[\d.eE+\-,:\s]*")


class CommandError(Exception):
    """Bad input found by the command line: the message is '<file or option>: <problem>'."""


class OptionParser(argparse.ArgumentParser):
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


def or_list(names: Iterable[str], prefix: str = "") -> str:
    """'--kind a or --kind b' from names and a prefix."""
    return " or ".join(f"{prefix}{name}" for name in names)


# ----------------------------------------------------------------------------------------------
# value types


def number(text: str) -> float:
    """A finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def integer(text: str) -> int:
    """An int."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def vector(text: str) -> list[float]:
    """'X,Y,Z' (or separated by spaces): three finite floats."""
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}")
    try:
        return [number(p) for p in parts]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}") from None


def frame_range(text: str) -> tuple[int, int]:
    """'A:B' (both included) or 'A' (one frame)."""
    from .._validate import frame_range as check_range

    match = re.fullmatch(r"\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected A:B (first and last frame, integers), got {text!r}")
    first = int(match.group(1))
    last = first if match.group(2) is None else int(match.group(2))
    try:
        return check_range(first, last)
    except ProxygridError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("frames: ")) from None


def size(text: str) -> tuple[int, int]:
    """'WxH' in pixels."""
    from ..render.options import parse_size

    try:
        return parse_size(text)
    except ProxygridError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("size=")) from None


def camera(text: str) -> Any:
    """A view name or 'px,py,pz:fx,fy,fz:ux,uy,uz'."""
    from ..render.options import parse_camera

    try:
        return parse_camera(text)
    except ProxygridError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def overlays(text: str) -> tuple[str, ...]:
    """Some overlay names, comma separated, each once."""
    from ..render.options import OVERLAYS

    names = tuple(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    bad = [n for n in names if n not in OVERLAYS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"expected some of {','.join(OVERLAYS)} (comma separated), got {text!r}")
    return names


# ----------------------------------------------------------------------------------------------
# arguments and messages


def glue_negative_values(argv: Sequence[str]) -> list[str]:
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


def one_flag(message: str) -> str:
    """'sphere_style=...: problem' -> 'sphere-style: ...: problem'."""
    name, sep, rest = message.partition("=")
    return name.replace("_", "-") + ": " + rest if sep and name.isidentifier() else message


def as_flags(message: str) -> str:
    """A library message in the command line's words: 'material: b=-1.0: ...' -> '--b=-1.0: ...'."""
    message = " ".join(message.split())
    message = re.sub(r"^(material|force)(?: at frame \S+)?: (?=\w+[=:])", "", message)
    message = re.sub(r"^force\.", "", message)
    match = re.match(r"(\w+)(?=[=:])", message)
    if match and match.group(1) in FLAGS:
        message = FLAGS[match.group(1)] + message[match.end():]
    return message
