"""Force and Material: what pushes and what it pushes on. Any numeric field may be keyframed."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from solver import Coefficients, SolverError

from ._errors import SceneError
from .scene.keyframes import Track, track
from .registry import DEFAULT_FORCE_KIND, FORCE_KINDS, kinds_with


class ForceState(NamedTuple):
    """A force at one frame: plain values."""

    center: np.ndarray
    direction: np.ndarray  # unit vector
    magnitude: float
    force_radius: float
    deform_radius: float
    kind: str = DEFAULT_FORCE_KIND
    end: np.ndarray | None = None  # the segment's second point, for a kind along a segment

    @property
    def on(self) -> bool:
        return self.magnitude != 0.0

    @property
    def segment(self) -> tuple[np.ndarray, np.ndarray]:
        """(a, b): the segment the force acts along (a == b for a point force)."""
        a = np.asarray(self.center, dtype=float)
        return a, (a if self.end is None else np.asarray(self.end, dtype=float))


@dataclass(frozen=True, eq=False)
class Force:
    """A pressure pushing on the surface near ``center``.

    Parameters
    ----------
    center : (3,) float or {frame: (3,)}
        Where the force acts (the thesis's locator), in the mesh's units.
    direction : (3,) float or {frame: (3,)}
        The direction the surface is pushed; normalized, must not be zero.
    magnitude : float or {frame: float}
        Pressure (force per unit area) on the grid nodes within ``force_radius``; 0 switches it off,
        a negative value pulls.
    force_radius : float or {frame: float}
        Radius of the loaded area around the center (> 0).
    deform_radius : float or {frame: float}
        Radius of the deformation sphere: nothing outside it moves (> 0).
    kind : {"sphere", "line", "radial"}
        "sphere" (default): the load along ``direction`` on the nodes within ``force_radius`` of
        ``center``. "line": the load spread along the segment from ``center`` to ``end``; the force
        region and the deformation region are the capsules of those radii around it (a finger or an
        edge pressing). "radial": the load along the surface's own outward normal at each node
        (``direction`` is ignored and may be None): a positive magnitude inflates, a negative one
        sucks in.
    end : (3,) float or {frame: (3,)}, optional
        The second end of a "line" force's segment (required for "line", unused otherwise).
    """

    center: Any
    direction: Any
    magnitude: Any
    force_radius: Any
    deform_radius: Any
    kind: str = DEFAULT_FORCE_KIND
    end: Any = None
    tracks: dict[str, Track] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in FORCE_KINDS:
            raise SceneError(f"force.kind={self.kind!r}: expected one of {tuple(FORCE_KINDS)}")
        kind = FORCE_KINDS[self.kind]
        direction = self.direction
        if not kind.uses_direction and direction is None:
            direction = [0.0, 0.0, 1.0]  # unused: the load follows the surface's normal
        tracks = {
            "center": track("force.center", self.center, vector=True),
            "direction": track("force.direction", direction, vector=True),
            "magnitude": track("force.magnitude", self.magnitude),
            "force_radius": track("force.force_radius", self.force_radius),
            "deform_radius": track("force.deform_radius", self.deform_radius),
        }
        if kind.needs_end:
            if self.end is None:
                raise SceneError(f"force.end: a {self.kind} force needs its second point, end=[x, y, z]")
            tracks["end"] = track("force.end", self.end, vector=True)
        elif self.end is not None:
            raise SceneError(f"force.end: only a {' or '.join(kinds_with(needs_end=True))} force has an end "
                             f"(this force's kind is {self.kind!r})")
        norms = np.linalg.norm(tracks["direction"].values, axis=1)
        if np.any(norms == 0):
            raise SceneError("force.direction: must not be the zero vector")
        for name in ("force_radius", "deform_radius"):
            if np.any(tracks[name].values <= 0):
                raise SceneError(f"force.{name}: must be > 0, got {tracks[name].values.min():g}")
        object.__setattr__(self, "tracks", tracks)

    def at(self, frame: float) -> ForceState:
        """The force's values at ``frame``."""
        t = self.tracks
        direction = t["direction"].at(frame)
        norm = np.linalg.norm(direction)
        if norm == 0:  # keyframes that pass through zero between keys
            raise SceneError(f"force.direction: interpolates to the zero vector at frame {frame:g}")
        return ForceState(
            center=t["center"].at(frame),
            direction=direction / norm,
            magnitude=t["magnitude"].at(frame),
            force_radius=t["force_radius"].at(frame),
            deform_radius=t["deform_radius"].at(frame),
            kind=self.kind,
            end=t["end"].at(frame) if "end" in t else None,
        )

    @property
    def key_frames(self) -> np.ndarray:
        """Every frame at which some field has a key."""
        return np.unique(np.concatenate([t.frames for t in self.tracks.values()]))


MATERIAL_FIELDS = ("b", "c", "d", "density", "damping", "su0", "su1", "sv0", "sv1", "yield_limit", "creep")


class MaterialState(NamedTuple):
    """A material at one frame: the solver's coefficients, the four boundary slopes, plasticity."""

    coefficients: Coefficients
    slopes: tuple[float, float, float, float]
    yield_limit: float = 0.0
    creep: float = 0.0


@dataclass(frozen=True, eq=False)
class Material:
    """The elastic sheet: stiffness, density, damping and boundary slopes (the thesis's names).

    Parameters
    ----------
    b, c, d : float or {frame: float}
        Stiffness along u, mixed, along v (b, d > 0, c > -2 sqrt(b d)); b = d = D, c = 2 D is an
        isotropic plate of bending stiffness D. Units: pressure times length^4 per length.
    density : float or {frame: float}
        Mass per unit area (>= 0): more is slower, heavier wobbling.
    damping : float or {frame: float}
        Viscous damping (>= 0): more settles faster.
    su0, su1, sv0, sv1 : float or {frame: float}
        Slopes at the clamped edge of the region toward -u, +u, -v, +v, along the region's normal
        (0: the deformed surface leaves its surroundings with no crease).
    yield_limit : float or {frame: float}
        Plasticity (scenes): the elastic displacement, as a fraction of the deformation radius,
        below which the body stays purely elastic (>= 0).
    creep : float or {frame: float}
        Plasticity (scenes), per second (>= 0): how fast the part of the displacement beyond the
        yield becomes permanent. 0 (the default) is a purely elastic body.
    """

    b: Any = 1.0
    c: Any = 2.0
    d: Any = 1.0
    density: Any = 1.0
    damping: Any = 0.0
    su0: Any = 0.0
    su1: Any = 0.0
    sv0: Any = 0.0
    sv1: Any = 0.0
    yield_limit: Any = 0.0
    creep: Any = 0.0
    tracks: dict[str, Track] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        tracks = {name: track(f"material.{name}", getattr(self, name)) for name in MATERIAL_FIELDS}
        object.__setattr__(self, "tracks", tracks)
        # every field is piecewise linear between the union of keys, and the rules are convex
        # there, so checking at every key checks every frame
        for frame in self.key_frames:
            self.at(frame)

    @property
    def key_frames(self) -> np.ndarray:
        return np.unique(np.concatenate([t.frames for t in self.tracks.values()]))

    def at(self, frame: float) -> MaterialState:
        """The coefficients and slopes at ``frame``; SceneError if they break a rule there."""
        v = {name: t.at(frame) for name, t in self.tracks.items()}
        try:
            coefficients = Coefficients(v["b"], v["c"], v["d"], v["density"], v["damping"])
        except SolverError as err:
            where = "" if len(self.key_frames) == 1 else f" at frame {frame:g}"
            raise SceneError(f"material{where}: {err}".replace("coefficient ", "")) from None
        for name in ("yield_limit", "creep"):
            if v[name] < 0:
                where = "" if len(self.key_frames) == 1 else f" at frame {frame:g}"
                raise SceneError(f"material{where}: {name}={v[name]:g}: must be >= 0")
        return MaterialState(
            coefficients, (v["su0"], v["su1"], v["sv0"], v["sv1"]), v["yield_limit"], v["creep"]
        )


def force_list(forces: Any, error: type[Exception] = SceneError) -> list[Force]:
    """``forces`` (one Force, or a sequence of them) as a list; ``error`` naming the first that is not a
    proxygrid.Force (``forces[i]``)."""
    out = [forces] if isinstance(forces, Force) else list(forces)
    for i, f in enumerate(out):
        if not isinstance(f, Force):
            raise error(f"forces[{i}]: expected a proxygrid.Force, got {type(f).__name__}")
    return out
