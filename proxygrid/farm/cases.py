"""The cases of a parameter sweep: which scene keys take which values, and each case's scene document.

A parameter is a scene-file key path: ``material.b``, ``force[0].magnitude`` (``force[i]`` the i-th
``[[force]]`` table counted from 0, as ``forces[i]`` in Python), ``grid.resolution``, ``fps``,
``scheme``... Its values are a list, or ``start:stop:count`` (``count`` evenly spaced values, both
ends included). The cases are the cartesian product of the values, the first parameter varying
slowest. Each case is the scene file's own TOML document with its values put in, checked as the file
is (`proxygrid.scene.scenefile.spec_from_doc`), so a bad value fails its case with the file's own message.

In a scene file the ``[sweep]`` table says the same::

    [sweep]
    "material.b" = [0.5, 1, 2]
    "force[0].magnitude" = "10:40:4"       # quote keys that hold dots or brackets

On the command line, ``--set material.b=0.5,1,2 --set force[0].magnitude=10:40:4`` (a ``--set`` of a
key the file sweeps replaces its values).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import tomllib
from collections.abc import Iterable
from typing import Any

from .._errors import ProxygridError

__all__ = ["KEY", "apply", "cases", "check_keys", "parse_set", "parse_values", "sweep_table"]

#: A parameter's key path: names joined by dots, each optionally indexed ``[i]``.
KEY = re.compile(r"[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*")
_STEP = re.compile(r"([A-Za-z_]\w*)(?:\[(\d+)\])?")
_RANGE = re.compile(r"\s*([^:\s]+)\s*:\s*([^:\s]+)\s*:\s*(\d+)\s*")


def _range(key: str, text: str) -> list[float] | None:
    """'a:b:n' -> n values from a to b, both included; None when ``text`` is not a range."""
    match = _RANGE.fullmatch(text)
    if not match:
        return None
    try:
        start, stop = float(match.group(1)), float(match.group(2))
    except ValueError:
        raise ProxygridError(f"{key}: expected start:stop:count (numbers and a whole count), got {text!r}") from None
    count = int(match.group(3))
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ProxygridError(f"{key}: expected start:stop:count with finite ends and a count >= 1, got {text!r}")
    if count == 1:
        return [start]
    return [start + (stop - start) * i / (count - 1) for i in range(count)]


def parse_values(key: str, text: str) -> list[Any]:
    """A ``--set`` value: 'a:b:n', or values separated by commas (TOML values: numbers, true/false,
    [x, y, z] vectors, quoted or bare strings)."""
    values = _range(key, text)
    if values is not None:
        return values
    if not text.strip():
        raise ProxygridError(f"{key}: no values (expected v1,v2,... or start:stop:count)")
    try:
        return list(tomllib.loads(f"v = [{text}]")["v"])
    except tomllib.TOMLDecodeError:
        items = [item.strip() for item in text.split(",")]
        if any(not item or any(c in item for c in "[]{}=\"'") for item in items):
            raise ProxygridError(f"{key}: cannot read the values {text!r} (expected v1,v2,... or "
                                 "start:stop:count)") from None
        return items


def check_key(key: str) -> str:
    """A parameter's key path, or ProxygridError naming it."""
    if not KEY.fullmatch(key):
        raise ProxygridError(f"{key!r}: not a scene key (expected e.g. material.b, force[0].magnitude, "
                             "grid.resolution)")
    if key.split(".")[0].split("[")[0] == "sweep":
        raise ProxygridError(f"{key}: a sweep cannot sweep its own [sweep] table")
    return key


def parse_set(text: str) -> tuple[str, list[Any]]:
    """'key=values' (a ``--set``) -> (key, values)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep:
        raise ProxygridError(f"{text!r}: expected KEY=VALUES, e.g. material.b=0.5,1,2 or force[0].magnitude=10:40:4")
    return check_key(key), parse_values(key, values)


def _flatten(table: dict[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def sweep_table(label: str, doc: dict[str, Any]) -> dict[str, list[Any]]:
    """The parameters of a scene document's ``[sweep]`` table (nested tables are dotted keys)."""
    table = doc.get("sweep", {})
    if not isinstance(table, dict):
        raise ProxygridError(f"{label}: sweep: expected a table [sweep] of key = [values] or \"start:stop:count\"")
    params: dict[str, list[Any]] = {}
    for key, value in _flatten(table):
        where = f"{label}: sweep.{key}"
        try:
            check_key(key)
            values = _range(key, value) if isinstance(value, str) else None
        except ProxygridError as err:
            raise ProxygridError(f"{label}: sweep.{err}") from None
        if values is None:
            values = value if isinstance(value, list) else [value]
        if not values:
            raise ProxygridError(f"{where}: no values")
        params[key] = list(values)
    return params


def _steps(key: str) -> list[tuple[str, int | None]]:
    return [(m.group(1), None if m.group(2) is None else int(m.group(2))) for m in map(_STEP.fullmatch, key.split("."))]


def check_keys(label: str, doc: dict[str, Any], keys: Iterable[str]) -> None:
    """Every indexed step of every key names a table that the document has (``force[2]`` needs three
    ``[[force]]`` tables); ProxygridError before any case runs."""
    for key in keys:
        node: Any = doc
        for name, index in _steps(key):
            if not isinstance(node, dict):
                break
            node = node.get(name)
            if index is not None:
                count = len(node) if isinstance(node, list) else (1 if isinstance(node, dict) else 0)
                if index >= count:
                    raise ProxygridError(f"{label}: {key}: the scene has {count} [[{name}]] table"
                                         f"{'' if count == 1 else 's'} ({name}[i] counts from 0)")
                node = node[index] if isinstance(node, list) else node


def apply(doc: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``doc`` with each key path set to its value (missing tables are made)."""
    out = copy.deepcopy(doc)
    out.pop("sweep", None)
    for key, value in values.items():
        node: Any = out
        steps = _steps(key)
        for name, index in steps[:-1]:
            node = node.setdefault(name, {}) if index is None else _indexed(node, name, index)
            if not isinstance(node, dict):
                raise ProxygridError(f"{key}: {name} is not a table in the scene")
        name, index = steps[-1]
        if index is None:
            node[name] = value
        else:
            items = node.get(name)
            if not isinstance(items, list) or index >= len(items):
                raise ProxygridError(f"{key}: the scene has no {name}[{index}]")
            items[index] = value
    return out


def _indexed(node: dict[str, Any], name: str, index: int) -> Any:
    items = node.get(name)
    if isinstance(items, dict) and index == 0:
        return items
    if not isinstance(items, list) or index >= len(items):
        raise ProxygridError(f"{name}[{index}]: the scene has no such table")
    return items[index]


def cases(params: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """The cartesian product of the values: one {key: value} per case, the first key varying slowest."""
    keys = list(params)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(params[k] for k in keys))]
