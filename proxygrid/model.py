"""Force and Material: what pushes and what it pushes on. Any numeric field may be keyframed."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from solver import Coefficients, SolverError

from ._errors import SceneError
from .keyframes import Track, track


class ForceState(NamedTuple):
    """A force at one frame: plain values."""

    center: np.ndarray
    direction: np.ndarray  # unit vector
    magnitude: float
    force_radius: float
    deform_radius: float

    @property
    def on(self) -> bool:
        return self.magnitude != 0.0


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
    """

    center: Any
    direction: Any
    magnitude: Any
    force_radius: Any
    deform_radius: Any
    tracks: dict[str, Track] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        tracks = {
            "center": track("force.center", self.center, vector=True),
            "direction": track("force.direction", self.direction, vector=True),
            "magnitude": track("force.magnitude", self.magnitude),
            "force_radius": track("force.force_radius", self.force_radius),
            "deform_radius": track("force.deform_radius", self.deform_radius),
        }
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
        )

    @property
    def key_frames(self) -> np.ndarray:
        """Every frame at which some field has a key."""
        return np.unique(np.concatenate([t.frames for t in self.tracks.values()]))


MATERIAL_FIELDS = ("b", "c", "d", "density", "damping", "su0", "su1", "sv0", "sv1")


class MaterialState(NamedTuple):
    """A material at one frame: the solver's coefficients and the four boundary slopes."""

    coefficients: Coefficients
    slopes: tuple[float, float, float, float]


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
        return MaterialState(coefficients, (v["su0"], v["su1"], v["sv0"], v["sv1"]))
