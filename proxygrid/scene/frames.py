"""A scene's frames: the frame record and its arrays, made when first read."""

from __future__ import annotations

import numpy as np

from ..stats import FrameStats


class FrameArrays:
    """A frame's (vertices, displacement) in the input's vertex order, made on first use from the
    rows that differ from the rest mesh, then kept (read-only) and shared by unchanged frames."""

    __slots__ = ("_rest", "_loaded", "_rows", "_made")

    def __init__(self, rest: np.ndarray, loaded: np.ndarray | None = None, rows: np.ndarray | None = None):
        self._rest, self._loaded, self._rows = rest, loaded, rows
        self._made: tuple[np.ndarray, np.ndarray] | None = None

    def get(self) -> tuple[np.ndarray, np.ndarray]:
        if self._made is None:
            d = np.zeros(self._rest.shape)  # calloc: only the rows written are touched
            v = self._rest.copy()
            if self._loaded is not None and self._loaded.size:
                d[self._loaded] = self._rows
                v[self._loaded] += self._rows
            v.flags.writeable = False
            d.flags.writeable = False
            self._made = (v, d)
            self._loaded = self._rows = None
        return self._made


class Frame:
    """One frame of a scene.

    Attributes
    ----------
    number : int
    vertices : (n, 3) float
        Deformed vertices in the input's vertex order (read-only: frames that did not change share
        their arrays; copy before editing). Made when first read, so a run that only looks at stats
        pays nothing for the whole mesh.
    displacement : (n, 3) float
        ``vertices`` minus the rest positions (read-only).
    stats : FrameStats
        What the frame did (`proxygrid.stats.FrameStats`): solves, factorizations and substeps,
        why it was skipped, seconds by stage, the proxy grids in use and their node displacements,
        pieces made to follow or left unmoved. Also readable as ``stats["solves"]``.
    """

    __slots__ = ("number", "stats", "_arrays")

    def __init__(
        self,
        number: int,
        vertices: np.ndarray | None = None,
        displacement: np.ndarray | None = None,
        stats: FrameStats | None = None,
        *,
        arrays: FrameArrays | None = None,
    ) -> None:
        self.number = number
        self.stats = FrameStats() if stats is None else stats
        if arrays is None:
            arrays = FrameArrays(np.asarray(vertices))
            arrays._made = (np.asarray(vertices), np.asarray(displacement))
        self._arrays = arrays

    @property
    def vertices(self) -> np.ndarray:
        return self._arrays.get()[0]

    @property
    def displacement(self) -> np.ndarray:
        return self._arrays.get()[1]

    def __repr__(self) -> str:
        return f"Frame({self.number}, skipped={self.stats.get('skipped')!r}, solves={self.stats.get('solves')})"
