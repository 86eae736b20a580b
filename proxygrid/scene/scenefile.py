"""Scene files: a mesh, a material and forces over frames, in TOML.

A scene file names a mesh (a path relative to the file), the material, the forces (``[[force]]``
tables, any numeric field constant or keyframed), the frame range, the time options, the proxy-grid
options and where the frames go::

    mesh = "sheet.obj"
    frames = [1, 48]
    fps = 24

    [material]
    density = 1.0
    damping = {1 = 0.0, 24 = 4.0}          # keyframes: {frame = value}, linear between keys
    yield_limit = 0.05                     # plasticity: beyond 5 % of the deformation radius,
    creep = 2.0                            # the displacement becomes permanent at this rate per second

    [[force]]
    center = {1 = [-0.5, 0, 0], 48 = [0.5, 0, 0]}
    direction = [0, 0, -1]
    magnitude = {1 = 0.0, 12 = 200.0}
    force_radius = 0.15
    deform_radius = 0.45

    [[force]]                              # a line force: an edge pressing along a segment
    kind = "line"                          # "sphere" (default), "line" or "radial"
    center = [0, -0.3, 0]
    end = [0, 0.3, 0]                      # the segment's second point (line forces only)
    direction = [0, 0, -1]                 # optional for a radial force (it pushes along the normal)
    magnitude = 100.0
    force_radius = 0.05
    deform_radius = 0.3

    [grid]
    resolution = 33

    [output]
    format = "obj"                         # obj | ply (one file per frame), usd | pc2 (one cache)

Every error is a `SceneError` whose one-line message starts with the file's name and names the key:
``scene.toml: force[1].magnitude: expected a number, got 'big'``. ``force[k]`` is the k-th
``[[force]]`` table, counted from 1. `read_scene_file` checks the file without loading the mesh;
`load_scene` also builds the `Scene`.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import _validate
from .._errors import ProxygridError, ProxygridMemoryError, SceneError
from ..model import MATERIAL_FIELDS, Force, Material
from ..registry import (
    DEFAULT_FORCE_KIND,
    DEFAULT_OUTPUT_FORMAT,
    DEFAULT_REGION,
    FORCE_KINDS,
    OUTPUT_FORMATS,
    REGIONS,
    kinds_with,
    projection_names,
)

__all__ = ["FORMATS", "Output", "SceneFile", "SceneSpec", "load_scene", "read_scene_file"]

#: Output file formats (`proxygrid.registry.OUTPUT_FORMATS`), the default first.
FORMATS = tuple(OUTPUT_FORMATS)

TOP_KEYS = ("mesh", "frames", "fps", "dt", "start_frame", "scheme", "rho_inf", "max_substeps", "material", "force",
            "grid", "output", "render", "sweep")  # [sweep]: read by `proxygrid.farm.cases`, not here
FORCE_KEYS = ("center", "direction", "magnitude", "force_radius", "deform_radius", "kind", "end")
#: The [[force]] keys every force needs (``direction`` too, but for a radial force; ``end`` for a line force).
FORCE_REQUIRED = ("center", "magnitude", "force_radius", "deform_radius")
GRID_KEYS = ("resolution", "spacing", "projection", "region", "u_axis")
#: The [grid] keys that name a choice, and the names they take.
GRID_CHOICES = {"projection": projection_names(), "region": tuple(REGIONS)}
OUTPUT_KEYS = ("dir", "format")
RENDER_KEYS = ("view", "position", "focal_point", "up", "color", "size", "background", "cmap", "clim", "overlays",
               "sphere_style", "smooth_shading", "show_edges", "scalar_bar", "frame_label", "anti_aliasing")
_TABLES = {"material": MATERIAL_FIELDS, "force": FORCE_KEYS, "grid": GRID_KEYS, "output": OUTPUT_KEYS,
           "render": RENDER_KEYS}


@dataclass(frozen=True)
class Output:
    """Where frames go: a directory (None: not set in the file) and a file format."""

    dir: Path | None = None
    format: str = DEFAULT_OUTPUT_FORMAT


@dataclass(frozen=True)
class SceneSpec:
    """A checked scene file, before its mesh is loaded.

    Attributes
    ----------
    path : Path
        The scene file.
    mesh : Path
        The mesh file, resolved against the scene file's folder.
    material : Material
    forces : list of Force
    options : dict
        The Scene keywords the file sets (fps, dt, start_frame, scheme, rho_inf and the [grid] keys); the
        others keep Scene's defaults.
    frames : (int, int) or None
        The frame range, both ends included, or None if the file sets none.
    output : Output
    render : dict
        The keywords of `proxygrid.render.frames.render_frames` that the ``[render]`` table sets (``camera``
        from ``view`` or from ``position``, ``focal_point`` and ``up``); how frames look when they
        are rendered (``--render``), not whether they are.
    """

    path: Path
    mesh: Path
    material: Material
    forces: list[Force]
    options: dict[str, Any] = field(default_factory=dict)
    frames: tuple[int, int] | None = None
    output: Output = field(default_factory=Output)
    render: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SceneFile:
    """A loaded scene file: the Scene, the frame range and the output settings."""

    path: Path
    scene: Any  # proxygrid.Scene
    frames: tuple[int, int] | None
    output: Output
    spec: SceneSpec


def load_scene(path: str | Path) -> SceneFile:
    """Read a TOML scene file and build its Scene (loading the mesh).

    Parameters
    ----------
    path : str or os.PathLike
        The scene file. The mesh path and ``[output] dir`` in it are relative to its folder.

    Returns
    -------
    SceneFile

    Raises
    ------
    SceneError
        Unreadable file, TOML syntax, unknown key, wrong type or value, missing or unreadable mesh;
        one line that starts with the file's name.
    """
    spec = read_scene_file(path)
    return SceneFile(spec.path, build_scene(spec), spec.frames, spec.output, spec)


def build_scene(spec: SceneSpec, mesh: Any = None) -> Any:
    """The Scene of a checked scene file (on ``mesh``, its mesh already loaded, if given); its errors
    are prefixed with the file's name."""
    from .scene import Scene

    try:
        scene = Scene(spec.mesh if mesh is None else mesh, material=spec.material, forces=spec.forces, **spec.options)
    except ProxygridError as err:
        message = re.sub(rf"^({'|'.join(GRID_KEYS)})(?=[=:])", r"grid.\1", _one_line(err))
        kind = ProxygridMemoryError if isinstance(err, MemoryError) else SceneError
        raise kind(f"{_label(spec.path)}: {message}") from None
    return scene


def read_scene_file(path: str | Path) -> SceneSpec:
    """Read and check a TOML scene file without loading its mesh (see `load_scene`)."""
    path = Path(path)
    return spec_from_doc(path, read_scene_doc(path))


def spec_from_doc(path: str | Path, doc: dict[str, Any]) -> SceneSpec:
    """Check a parsed scene document as the file ``path`` (relative paths are read from its folder)."""
    path = Path(path)
    return _Reader(_label(path), path).read(doc)


def read_scene_doc(path: str | Path) -> dict[str, Any]:
    """A scene file's TOML document, parsed but not checked."""
    path = Path(path)
    label = _label(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(f"{label}: no such file") from None
    except IsADirectoryError:
        raise SceneError(f"{label}: is a directory, not a scene file") from None
    except OSError as err:
        raise SceneError(f"{label}: cannot read: {err.strerror or err}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise SceneError(f"{label}: line {line}: not UTF-8 text") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{label}: {_toml_error(err, text)}") from None
    return doc


def _label(path: Path) -> str:
    return str(path)


def _one_line(err: Exception) -> str:
    return " ".join(str(err).split())


def _toml_error(err: tomllib.TOMLDecodeError, text: str) -> str:
    """'line 3, column 7: invalid value' from tomllib's 'Invalid value (at line 3, column 7)'."""
    message = str(err)
    match = re.match(r"(?s)(.*?)\s*\(at (line \d+, column \d+|end of document)\)\s*$", message)
    if not match:
        return f"TOML syntax error: {_one_line(err)}"
    what, where = match.groups()
    what = what[:1].lower() + what[1:]
    if where == "end of document":
        where = f"line {text.count(chr(10)) + 1} (the end of the file)"
    return f"{where}: {_one_line(what) or 'TOML syntax error'}"


def _home(table: str) -> str:
    """Where a key belongs, for a message: 'in [grid]', 'in [[force]]', 'at the top level'."""
    if not table:
        return "at the top level"
    return "in [[force]]" if table == "force" else f"in [{table}]"


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return repr(value)


class _Reader:
    """Checks one parsed scene document; every message starts with the file's label."""

    def __init__(self, label: str, path: Path) -> None:
        self.label = label
        self.path = path
        self.folder = path.resolve().parent

    def fail(self, key: str, problem: str) -> SceneError:
        return SceneError(f"{self.label}: {key}: {problem}")

    # ---- keys

    def check_keys(self, where: str, table: dict[str, Any], valid: tuple[str, ...]) -> None:
        for key in table:
            if key in valid:
                continue
            name = f"{where}.{key}" if where else key
            table = where.split("[")[0]
            elsewhere = {k: t for t, keys in _TABLES.items() if t != table for k in keys}
            elsewhere.update({k: "" for k in TOP_KEYS if table})
            hint = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
            if key in elsewhere:  # an exact key of another table is the better hint ('creep' is not 'sweep')
                problem = f"unknown key here; it belongs {_home(elsewhere[key])}"
            elif hint:
                problem = f"unknown key; did you mean {hint[0]!r}?"
            elif hint := difflib.get_close_matches(key, list(elsewhere), n=1, cutoff=0.6):
                problem = f"unknown key; did you mean {hint[0]!r} {_home(elsewhere[hint[0]])}?"
            else:
                problem = f"unknown key; expected one of {', '.join(valid)}"
            raise self.fail(name, problem)

    def table(self, doc: dict[str, Any], key: str) -> dict[str, Any]:
        value = doc.get(key, {})
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a table [{key}], got {_type_name(value)}")
        return value

    # ---- values

    def number(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {_type_name(value)}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value!r}")
        return value

    def integer(self, key: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                raise self.fail(key, f"expected an integer, got {value!r} (write {int(value)})")
            raise self.fail(key, f"expected an integer, got {_type_name(value)}")
        return value

    def string(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"expected a string, got {_type_name(value)}")
        return value

    def choice(self, key: str, value: str, names: tuple[str, ...]) -> str:
        """One of ``names``: 'key='value': expected one of (...)'."""
        try:
            return _validate.choice(key, value, names, SceneError)
        except SceneError as err:
            raise SceneError(f"{self.label}: {err}") from None

    def vector(self, key: str, value: Any) -> list[float]:
        if not isinstance(value, list):
            raise self.fail(key, f"expected a 3-vector [x, y, z], got {_type_name(value)}")
        if len(value) != 3:
            raise self.fail(key, f"expected a 3-vector [x, y, z], got {len(value)} values")
        return [self.number(f"{key}[{i}]", x) for i, x in enumerate(value)]

    def keyframed(self, key: str, value: Any, *, vector: bool = False) -> Any:
        """A constant, or keyframes {frame = value} with frame keys that are numbers."""
        convert = self.vector if vector else self.number
        if not isinstance(value, dict):
            return convert(key, value)
        if not value:
            raise self.fail(key, "keyframes are empty")
        keys: dict[str, Any] = {}
        for frame, v in value.items():
            try:
                number = float(frame)
            except ValueError:
                number = math.nan
            if isinstance(v, dict) and frame.isdigit():  # {1.5 = 2} is the dotted key 1 -> 5
                raise self.fail(key, f"keyframe {frame!r} holds a table; quote fractional frames: \"{frame}.5\" = ...")
            if not math.isfinite(number):
                raise self.fail(key, f"keyframe {frame!r} is not a frame number")
            keys[frame] = convert(f"{key} at frame {frame}", v)
        frames = [float(k) for k in keys]
        if any(b <= a for a, b in zip(frames, frames[1:], strict=False)):
            raise self.fail(key, f"keyframes must be in increasing frame order, got {', '.join(keys)}")
        return keys

    # ---- the document

    def read(self, doc: dict[str, Any]) -> SceneSpec:
        self.check_keys("", doc, TOP_KEYS)
        if "mesh" not in doc:
            raise self.fail("mesh", 'missing: name the mesh file, e.g. mesh = "sheet.obj"')
        mesh_name = self.string("mesh", doc["mesh"])
        if not mesh_name.strip():
            raise self.fail("mesh", "is empty")
        mesh = self.folder / Path(mesh_name).expanduser()
        if not mesh.exists():
            raise self.fail("mesh", f"no such file: {mesh}")
        if mesh.is_dir():
            raise self.fail("mesh", f"is a directory: {mesh}")

        options: dict[str, Any] = {}
        for key in ("fps", "dt"):
            if key in doc:
                options[key] = self.number(key, doc[key])
        if "start_frame" in doc:
            options["start_frame"] = self.integer("start_frame", doc["start_frame"])
        if "max_substeps" in doc:
            options["max_substeps"] = self.integer("max_substeps", doc["max_substeps"])
        if "scheme" in doc:
            options["scheme"] = self.string("scheme", doc["scheme"])
        if "rho_inf" in doc:  # its range, and that only generalized-alpha takes one: Scene says
            options["rho_inf"] = self.number("rho_inf", doc["rho_inf"])

        grid = self.table(doc, "grid")
        self.check_keys("grid", grid, GRID_KEYS)
        if "resolution" in grid:
            options["resolution"] = self.integer("grid.resolution", grid["resolution"])
        if "spacing" in grid:
            options["spacing"] = self.number("grid.spacing", grid["spacing"])
        for key, names in GRID_CHOICES.items():
            if key in grid:
                options[key] = self.choice(f"grid.{key}", self.string(f"grid.{key}", grid[key]), names)
        if "u_axis" in grid:
            options["u_axis"] = self.vector("grid.u_axis", grid["u_axis"])

        forces = self.forces(doc.get("force", []))
        self.check_region(options.get("region", DEFAULT_REGION), forces)
        return SceneSpec(
            path=self.path,
            mesh=mesh,
            material=self.material(self.table(doc, "material")),
            forces=forces,
            options=options,
            frames=self.frames(doc["frames"]) if "frames" in doc else None,
            output=self.output(self.table(doc, "output")),
            render=self.render(self.table(doc, "render")),
        )

    def check_region(self, region: str, forces: list[Force]) -> None:
        """Every force's kind fits the region (a force along a segment needs a round region)."""
        unfit = _validate.first_unfit_force([f.kind for f in forces], region)
        if unfit is not None:
            fit = " or ".join(f'region = "{name}"' for name, r in REGIONS.items() if r.segments)
            raise self.fail("grid.region", f"{region!r} is the thesis's square around a point; force[{unfit + 1}] "
                                           f"is a {forces[unfit].kind} force and needs {fit}")

    def material(self, table: dict[str, Any]) -> Material:
        self.check_keys("material", table, MATERIAL_FIELDS)
        values = {k: self.keyframed(f"material.{k}", v) for k, v in table.items()}
        try:
            return Material(**values)
        except ProxygridError as err:
            raise SceneError(f"{self.label}: {_one_line(err)}") from None

    def forces(self, value: Any) -> list[Force]:
        if isinstance(value, dict):  # a single [force] table
            value = [value]
        if not isinstance(value, list) or not all(isinstance(f, dict) for f in value):
            raise self.fail("force", f"expected [[force]] tables, got {_type_name(value)}")
        forces = []
        for k, table in enumerate(value, start=1):
            where = f"force[{k}]"
            self.check_keys(where, table, FORCE_KEYS)
            kind = self.string(f"{where}.kind", table.get("kind", DEFAULT_FORCE_KIND))
            if kind not in FORCE_KINDS:
                raise self.fail(f"{where}.kind", f"expected one of {', '.join(FORCE_KINDS)}, got {kind!r}")
            self.check_force_keys(where, table, kind)
            values: dict[str, Any] = {
                key: self.keyframed(f"{where}.{key}", table[key], vector=key in ("center", "direction", "end"))
                for key in FORCE_KEYS if key in table and key != "kind"
            }
            values.setdefault("direction", None)
            values["kind"] = kind
            try:
                forces.append(Force(**values))
            except ProxygridError as err:
                raise SceneError(f"{self.label}: {_one_line(err).replace('force.', where + '.', 1)}") from None
        return forces

    def check_force_keys(self, where: str, table: dict[str, Any], kind: str) -> None:
        """The keys a force of this kind needs (direction unless it follows the normal, end for a
        segment) are there, and end only where it belongs."""
        what = FORCE_KINDS[kind]
        needed = [*FORCE_REQUIRED[:1], *(("direction",) if what.uses_direction else ()), *FORCE_REQUIRED[1:]]
        missing = [key for key in needed if key not in table]
        if missing:
            raise self.fail(where, f"missing {', '.join(missing)}")
        if what.needs_end and "end" not in table:
            raise self.fail(f"{where}.end", f"missing: a {kind} force needs its second point, end = [x, y, z]")
        if not what.needs_end and "end" in table:
            segments = kinds_with(needs_end=True)
            setting = " or ".join(f'kind = "{k}"' for k in segments)
            raise self.fail(f"{where}.end", f"only a {' or '.join(segments)} force has an end (this force's kind is "
                                            f"{kind!r}); set {setting}")

    def frames(self, value: Any) -> tuple[int, int]:
        if not isinstance(value, list) or len(value) != 2:
            got = f"{len(value)} values" if isinstance(value, list) else _type_name(value)
            raise self.fail("frames", f"expected [first, last], got {got}")
        first, last = (self.integer(f"frames[{i}]", v) for i, v in enumerate(value))
        try:
            return _validate.frame_range(first, last)
        except ProxygridError as err:
            raise SceneError(f"{self.label}: {err}") from None

    def output(self, table: dict[str, Any]) -> Output:
        self.check_keys("output", table, OUTPUT_KEYS)
        out_dir = None
        if "dir" in table:
            name = self.string("output.dir", table["dir"])
            if not name.strip():
                raise self.fail("output.dir", "is empty")
            out_dir = self.folder / Path(name).expanduser()
        fmt = self.string("output.format", table.get("format", DEFAULT_OUTPUT_FORMAT)).lower()
        if fmt not in FORMATS:
            raise self.fail("output.format", f"expected one of {', '.join(FORMATS)}, got {table['format']!r}")
        return Output(out_dir, fmt)  # type: ignore[arg-type]

    def boolean(self, key: str, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {_type_name(value)}")
        return value

    def render_camera(self, table: dict[str, Any]) -> dict[str, Any]:
        """[render]'s camera: ``view`` ("fit", "region" or a camera name), ``up`` (the model's up
        axis "x", "-z", ...; or, with ``position`` and ``focal_point``, the explicit camera's up
        vector), ``color``."""
        from ..render import options as ro

        out: dict[str, Any] = {}
        explicit = [k for k in ("position", "focal_point") if k in table]
        if "up" in table and (explicit or not isinstance(table["up"], str)):
            explicit.append("up")
        if "view" in table and table["view"] not in ro.FRAMINGS and explicit:
            raise self.fail(f"render.{explicit[0]}", "set either view or position, focal_point and up, not both")
        if explicit and len(explicit) < 3:
            missing = [k for k in ("position", "focal_point", "up") if k not in explicit]
            raise self.fail(f"render.{missing[0]}", "missing: an explicit camera needs position, focal_point and up")
        if "view" in table:
            view = self.string("render.view", table["view"])
            if view not in (*ro.FRAMINGS, *ro.CAMERAS):
                raise self.fail("render.view", f"expected one of {', '.join((*ro.FRAMINGS, *ro.CAMERAS))}, "
                                               f"got {view!r}")
            out["view" if view in ro.FRAMINGS else "camera"] = view
        if explicit:
            camera = [self.vector(f"render.{k}", table[k]) for k in ("position", "focal_point", "up")]
            try:
                out["camera"] = ro.check_camera(camera)
            except ProxygridError as err:
                raise self.fail("render.position", _one_line(err).split(": ", 1)[1]) from None
        elif "up" in table:
            try:
                out["up"] = ro.check_up(table["up"])
            except ProxygridError as err:
                raise self.fail("render.up", _one_line(err).split(": ", 1)[1]) from None
        if "color" in table:
            color = self.string("render.color", table["color"])
            if color not in ro.COLORINGS:
                raise self.fail("render.color", f"expected one of {', '.join(ro.COLORINGS)}, got {color!r}")
            out["color"] = color
        return out

    def render(self, table: dict[str, Any]) -> dict[str, Any]:
        from ..render import options as ro

        self.check_keys("render", table, RENDER_KEYS)
        out: dict[str, Any] = self.render_camera(table)
        if "size" in table:
            size = table["size"]
            if not isinstance(size, list) or len(size) != 2:
                raise self.fail("render.size", f"expected [width, height], got {_type_name(size)}")
            w, h = (self.integer(f"render.size[{i}]", v) for i, v in enumerate(size))
            try:
                out["size"] = ro.check_size((w, h))
            except ProxygridError as err:
                raise self.fail("render.size", _one_line(err).split(": ", 1)[1]) from None
        for key in ("background", "cmap"):
            if key in table:
                out[key] = self.string(f"render.{key}", table[key])
        if "clim" in table:
            clim = table["clim"]
            if not isinstance(clim, list) or len(clim) != 2:
                raise self.fail("render.clim", f"expected [low, high], got {_type_name(clim)}")
            low, high = (self.number(f"render.clim[{i}]", v) for i, v in enumerate(clim))
            if not low < high:
                raise self.fail("render.clim", f"expected [low, high] with low < high, got {clim!r}")
            out["clim"] = (float(low), float(high))
        if "overlays" in table:
            overlays = table["overlays"]
            if not isinstance(overlays, list):
                raise self.fail("render.overlays", f"expected a list such as [\"spheres\", \"arrow\"], got "
                                                   f"{_type_name(overlays)}")
            names = [self.string(f"render.overlays[{i}]", v) for i, v in enumerate(overlays)]
            for name in names:
                if name not in ro.OVERLAYS:
                    hint = difflib.get_close_matches(name, ro.OVERLAYS, n=1, cutoff=0.6)
                    more = f"; did you mean {hint[0]!r}?" if hint else f"; expected some of {', '.join(ro.OVERLAYS)}"
                    raise self.fail("render.overlays", f"unknown overlay {name!r}{more}")
            out["overlays"] = tuple(dict.fromkeys(names))
        if "sphere_style" in table:
            style = self.string("render.sphere_style", table["sphere_style"])
            if style not in ro.SPHERE_STYLES:
                raise self.fail("render.sphere_style", f"expected one of {', '.join(ro.SPHERE_STYLES)}, got {style!r}")
            out["sphere_style"] = style
        for key in ("smooth_shading", "show_edges", "scalar_bar", "frame_label", "anti_aliasing"):
            if key in table:
                out[key] = self.boolean(f"render.{key}", table[key])
        return out
