"""The sequence loop of a render: which frames, the survey that frames the camera and sets the color
range, and the loop that draws each frame or copies the one before when it draws the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .._errors import ProxygridError
from .overlays import Surface, overlay_reach, segment
from .pictures import FrameLabel, copy_png, save_png
from .stage import Stage
from ..scene.scene import Frame, Scene

__all__ = ["FIT_POINTS", "RenderSummary", "Shots", "render_sequence", "shots", "survey"]

#: The camera is framed on at most this many of the mesh's vertices (a seeded sample).
FIT_POINTS = 20000


@dataclass
class RenderSummary:
    """What a render did: images written, how many rendered and how many copied, seconds.

    ``status`` holds "rendered" or "copied" for each image, in order.
    """

    files: list[Path] = field(default_factory=list)
    rendered: int = 0
    copied: int = 0
    seconds: float = 0.0
    status: list[str] = field(default_factory=list)
    camera: list[tuple[float, ...]] | None = None  # (position, focal point, up) of every frame

    def add(self, target: Path, status: str) -> None:
        """Count image ``target``, "rendered" or "copied"."""
        if status == "rendered":
            self.rendered += 1
        else:
            self.copied += 1
        self.status.append(status)
        self.files.append(target)

    def as_dict(self) -> dict[str, Any]:
        return {
            "files": [str(f) for f in self.files],
            "rendered": self.rendered,
            "copied": self.copied,
            "seconds": self.seconds,
            "camera": self.camera,
        }


@dataclass
class Shots:
    """The frames to render: the scene they show, their numbers, and a fresh pass over them."""

    scene: Scene
    numbers: list[int]
    sequence: Callable[[], Iterable[Frame]]


def shots(frames: Scene | Iterable[Frame], scene: Scene | None, first: int | None, last: int | None) -> Shots:
    """The frames of a Scene from ``first`` to ``last`` (default start_frame to start_frame + 48),
    or frames already computed (held in memory) of ``scene``."""
    if isinstance(frames, Scene):
        a = frames.start_frame if first is None else int(first)
        b = a + 48 if last is None else int(last)
        if b < a:
            raise ProxygridError(f"frames: last ({b}) comes before first ({a})")
        return Shots(frames, list(range(a, b + 1)), lambda: frames.frames(a, b))
    if scene is None:
        raise ProxygridError("render_frames: frames given without scene= (the mesh and forces to draw)")
    held = list(frames)
    return Shots(scene, [f.number for f in held], lambda: iter(held))


def survey(shots: Shots, surface: Surface, overlays: Sequence[str], full: bool,
           region: bool = False) -> tuple[np.ndarray, float]:
    """(points to frame the camera on, the largest displacement of the sequence).

    The rest mesh (at most FIT_POINTS of it) and, when ``full``, every vertex any frame moves (a
    seeded sample) and the points its overlays reach; without ``full`` no frame is computed and the
    largest displacement is 0. With ``region`` (a close-up), the deformation regions only: the
    moved vertices and the reach of the deformation spheres and the overlays (the rest mesh when
    no force is ever on).
    """
    rest = surface.rest
    rng = np.random.default_rng(0)
    pick = rng.choice(len(rest), FIT_POINTS, replace=False) if len(rest) > FIT_POINTS else slice(None)
    fit = [rest[pick]]
    near: list[np.ndarray] = []
    reach_of = tuple(dict.fromkeys(("spheres", *overlays))) if region else overlays
    top = 0.0
    if full:
        for fr in shots.sequence():
            d = np.linalg.norm(fr.displacement, axis=1)
            moved = np.flatnonzero(d)
            if moved.size:
                top = max(top, float(d[moved].max()))
                if moved.size > FIT_POINTS // 10:
                    moved = rng.choice(moved, FIT_POINTS // 10, replace=False)
                near.append(np.asarray(fr.vertices)[moved])
            for f in shots.scene.forces:
                st = f.at(fr.number)
                if st.on:
                    near.extend(overlay_reach(st, reach_of, surface))
    if region and near:
        return np.concatenate(near), top
    return np.concatenate(fit + near), top


def _plain(states: Sequence[Any]) -> list[tuple]:
    """The force states as plain values, to compare two frames' overlays."""
    return [(s.kind, *(tuple(map(float, e)) for e in segment(s)), tuple(map(float, s.direction)),
             float(s.magnitude), float(s.force_radius), float(s.deform_radius)) for s in states]


def _same_picture(fr: Frame, prev: Frame, states: list, prev_states: list, grid: bool) -> bool:
    """Whether frame ``fr`` draws exactly what ``prev`` drew (then its image is a copy)."""
    if states != prev_states:
        return False
    if not (fr.vertices is prev.vertices or np.array_equal(fr.vertices, prev.vertices)):
        return False
    if not grid:
        return True
    grids, prev_grids = fr.stats.get("grids", []), prev.stats.get("grids", [])
    disp, prev_disp = fr.stats.get("grid_displacement", []), prev.stats.get("grid_displacement", [])
    if len(grids) != len(prev_grids) or len(disp) != len(prev_disp):
        return False
    same_grids = all(
        g is h or (np.array_equal(g.node_rest, h.node_rest, equal_nan=True) and np.array_equal(g.active, h.active))
        for g, h in zip(grids, prev_grids, strict=True)
    )
    return same_grids and all(np.array_equal(q, p) for q, p in zip(disp, prev_disp, strict=True))


def render_sequence(shots: Shots, targets: Sequence[Path], stage: Stage, *, name: str, label: FrameLabel | None,
                    copy_unchanged: bool, on_frame: Callable[[Frame, str], None] | None) -> RenderSummary:
    """Draw each frame of ``shots`` with ``stage`` to its target, or copy the image before when it
    draws the same (``copy_unchanged``); each frame's ``stats["render"]`` says which."""
    summary = RenderSummary()
    grid = "grid" in stage.options.overlays
    picture: np.ndarray | None = None  # the last picture rendered, without the frame label
    prev: tuple[Frame, list, Path] | None = None  # the frame before, its plain states, its image
    for fr, target in zip(shots.sequence(), targets, strict=True):
        states = [f.at(fr.number) for f in shots.scene.forces]
        plain = _plain(states)
        text = f"{name}   frame {fr.number}"
        if copy_unchanged and prev is not None and _same_picture(fr, prev[0], plain, prev[1], grid):
            if label is None:
                copy_png(prev[2], target)
            else:  # the same picture, another frame number
                save_png(label.draw(picture, text), target)
            status = "copied"
        else:
            picture = stage.draw(fr, states)
            save_png(picture if label is None else label.draw(picture, text), target)
            status = "rendered"
        fr.stats["render"] = status
        summary.add(target, status)
        prev = (fr, plain, target)
        if on_frame is not None:
            on_frame(fr, status)
    return summary
