"""Writing scene files: a scene's TOML document (as `tomllib` reads it) back to text, and a force
as its ``[[force]]`` table.

Only what scene files hold is written: strings, booleans, numbers, lists of them, inline tables of
keyframes (``{1 = 0.0, 6 = 40.0}``), tables and arrays of tables, one level deep.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any

from ..io.atomic import write_atomic
from .._errors import SceneError

__all__ = ["dumps", "force_table", "save_scene_document", "value_text"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(key: Any) -> str:
    text = _frame_key(key) if isinstance(key, (int, float)) else str(key)
    return text if _BARE_KEY.fullmatch(text) else json.dumps(text)


def _frame_key(frame: float) -> str:
    """A keyframe's frame as a key: 12 for 12.0, "12.5" quoted by `_key`."""
    return str(int(frame)) if float(frame).is_integer() else repr(float(frame))


def value_text(value: Any) -> str:
    """One TOML value: a string, boolean, number, list or inline table (keyframes)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) or hasattr(value, "dtype"):
        if hasattr(value, "tolist"):
            value = value.tolist()
            if isinstance(value, list):
                return value_text(value)
        if not math.isfinite(value):
            raise SceneError(f"{value!r}: a scene file holds finite numbers only")
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML's basic-string escapes
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {value_text(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        return "[" + ", ".join(value_text(v) for v in items) + "]"
    raise SceneError(f"{value!r}: cannot be written to a scene file")


def _lines(table: dict[str, Any]) -> list[str]:
    return [f"{_key(k)} = {value_text(v)}" for k, v in table.items() if v is not None]


def dumps(doc: dict[str, Any]) -> str:
    """The TOML text of a scene document: its plain keys, then its tables, then its arrays of tables."""
    def is_table_list(v: Any) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

    plain = {k: v for k, v in doc.items() if not isinstance(v, dict) and not is_table_list(v)}
    out = _lines(plain)
    for name, table in doc.items():
        if isinstance(table, dict):
            out += ["", f"[{_key(name)}]", *_lines(table)]
    for name, tables in doc.items():
        if is_table_list(tables):
            for table in tables:
                out += ["", f"[[{_key(name)}]]", *_lines(table)]
    return "\n".join(out) + "\n"


def _plain(value: Any) -> Any:
    """A Force field as scene-file values: keyframes {frame: value} with frame keys, arrays as lists."""
    if isinstance(value, dict):
        return {_frame_key(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [float(x) for x in value]
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def force_table(force: Any) -> dict[str, Any]:
    """The ``[[force]]`` table of a `proxygrid.Force` (its keyframes kept)."""
    table = {"kind": force.kind, "center": _plain(force.center)}
    if force.end is not None:
        table["end"] = _plain(force.end)
    if force.direction is not None:
        table["direction"] = _plain(force.direction)
    for name in ("magnitude", "force_radius", "deform_radius"):
        table[name] = _plain(getattr(force, name))
    return table


def relative_path(path: Path, folder: Path) -> str:
    """``path`` relative to ``folder`` where it can be (a scene file's paths are relative to it)."""
    try:
        return Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve())).as_posix()
    except ValueError:  # another drive
        return Path(path).resolve().as_posix()


def save_scene_document(path: str | os.PathLike, doc: dict[str, Any]) -> Path:
    """Write ``doc`` as the TOML scene file ``path``, atomically; returns the path."""
    target = Path(path)
    text = dumps(doc)
    write_atomic(target, lambda fh: fh.write(text.encode("utf-8")))
    return target
