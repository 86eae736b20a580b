"""What a deformation or a frame did, as dataclasses built in one place each.

`DeformReport` is filled by `proxygrid.deform` (and the static path a scene shares with it);
`FrameStats` is every frame's ``Frame.stats``; `RunSummary` is ``Scene.summary()``. The frame and
run records also read like the dicts they replace (``stats["solves"]``), for scripts written
against them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from ._warn import key_of

#: The stages a frame's time is reported in, seconds.
STAGES = ("region", "projection", "grid", "factorization", "solve", "transfer")


class _ItemAccess:
    """``record["name"]`` for ``record.name``, and ``get`` / ``keys`` like a dict."""

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __setitem__(self, key: str, value: Any) -> None:
        if key not in self.keys():
            raise KeyError(key)
        setattr(self, key, value)

    def __contains__(self, key: object) -> bool:
        return key in self.keys()

    def get(self, key: str, default: Any = None) -> Any:
        return getattr(self, key) if key in self.keys() else default

    def keys(self) -> tuple[str, ...]:
        return tuple(f.name for f in fields(self))  # type: ignore[arg-type]


def zero_times() -> dict[str, float]:
    """Seconds by stage, all zero."""
    return dict.fromkeys(STAGES, 0.0)


@dataclass
class DeformReport:
    """What a deformation did: grids built, pieces skipped and why.

    Attributes
    ----------
    grids : list of ProxyGrid
        The proxy grids built, one per piece solved.
    skipped : list of str
        Pieces of a region that were not deformed, each with why.
    unmoved : list of (k,) int
        Welded indices of vertices inside a region that were left unmoved (pieces not solved alone
        with no solved surface near to follow).
    followed : list of str
        Pieces of a region not solved alone that were made to follow the solved surface they sit
        on (`proxygrid.pipeline.follow`), each with why.
    timings : dict
        Seconds by stage: region, projection, grid, solve, transfer.
    warnings : list of str
        What the user must be told (each also issued as a `proxygrid.ProxygridWarning`): a region
        that catches no vertex, a piece made to follow or left unmoved, a force radius beyond the deformation radius,
        a peak displacement beyond it, a piece one map cannot hold and no atlas could cover. Each
        names the force and the piece.
    atlases : list of str
        The pieces covered by an atlas of overlapping charts (`proxygrid.pipeline.atlas`), each with
        its chart count and why one map could not hold it; their charts are in ``grids``.
    """

    grids: list = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    unmoved: list[np.ndarray] = field(default_factory=list)
    followed: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    atlases: list[str] = field(default_factory=list)

    def add_time(self, stage: str, seconds: float) -> None:
        self.timings[stage] = self.timings.get(stage, 0.0) + seconds


@dataclass
class FrameStats(_ItemAccess):
    """What one frame did.

    Attributes
    ----------
    solves, factorizations, substeps : int
        Counts for this frame.
    skipped : str or None
        None, or why the frame needed no solve.
    time : dict
        Seconds by stage (`STAGES`).
    grids : list of ProxyGrid
        The proxy grids in use.
    grid_displacement : list of (M, N, 3) float
        Each grid's node displacement as solved.
    unmoved : list of str
        Pieces of a region left unmoved (not solved alone, with nothing near to follow), each with why.
    followed : list of str
        Pieces made to follow the solved surface they sit on (such as an eye in the skin), each with why.
    warnings : list of str
        What the user must be told about this frame (as `DeformReport.warnings`); a scene issues
        each condition as a `proxygrid.ProxygridWarning` once, but every frame it holds in lists it.
    render : str or None
        Set by `proxygrid.render.frames.render_frames`: "rendered" or "copied".
    atlases : list of str
        The pieces covered by an atlas of overlapping charts (`DeformReport.atlases`): a static
        frame's; a scene in time keeps one map per piece.
    """

    solves: int = 0
    factorizations: int = 0
    substeps: int = 0
    skipped: str | None = None
    time: dict[str, float] = field(default_factory=zero_times)
    grids: list = field(default_factory=list)
    grid_displacement: list = field(default_factory=list)
    unmoved: list[str] = field(default_factory=list)
    followed: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    render: str | None = None
    atlases: list[str] = field(default_factory=list)


@dataclass
class RunSummary(_ItemAccess):
    """What a run did so far: frames, solves, factorizations, substeps, skipped frames by reason,
    seconds by stage, and ``warnings``: each condition warned about (`proxygrid._warn.Note.key`,
    the message without what changes from frame to frame) and the number of frames that listed it."""

    frames: int = 0
    solves: int = 0
    factorizations: int = 0
    substeps: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    time: dict[str, float] = field(default_factory=dict)
    warnings: dict[str, int] = field(default_factory=dict)

    def add(self, stats: FrameStats) -> None:
        """Count one frame."""
        self.frames += 1
        self.solves += int(stats.solves)
        self.factorizations += int(stats.factorizations)
        self.substeps += int(stats.substeps)
        if stats.skipped is not None:
            self.skipped[stats.skipped] = self.skipped.get(stats.skipped, 0) + 1
        for k, v in stats.time.items():
            self.time[k] = self.time.get(k, 0.0) + v
        for key in dict.fromkeys(key_of(w) for w in stats.warnings):
            self.warnings[key] = self.warnings.get(key, 0) + 1

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
