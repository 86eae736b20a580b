"""A scene's forces over one frame interval, at its substep times (DESIGN.md "Time": loads are
evaluated at each substep's own time, keyframes interpolated): `Timeline`, the forces' states (their
magnitude, center, direction and radii at frame k - 1 + j / n for the substep j that ends there,
t_0 .. t_n), and `FrameLoad`, one grid's load at those times."""

from __future__ import annotations

from typing import Iterator, Sequence

import numpy as np

from ..model import Force, ForceState
from ..pipeline.grid import ProxyGrid


class Timeline:
    """The forces over one frame interval, at its substep times: frames ``k - 1 + j / n``, j = 0 .. n
    (t_0 the previous frame, t_n this one), keyframes interpolated (`Track.at_frames`)."""

    def __init__(self, forces: Sequence[Force], k: int, substeps: int) -> None:
        self.forces, self.n = forces, substeps
        self.times = (k - 1) + np.arange(substeps + 1) / substeps
        self.states = [f.at(k) for f in forces]  # at t_n
        self.magnitudes = [f.tracks["magnitude"].at_frames(self.times) for f in forces]
        #: per force: a field other than the magnitude changes within the interval (it moves or turns)
        self.moves = [any(_changes(t, self.times) for name, t in f.tracks.items() if name != "magnitude")
                      for f in forces]

    def held(self, i: int) -> bool:
        """Force i is the same at every substep time of the interval."""
        m = self.magnitudes[i]
        return not self.moves[i] and bool(np.all(m == m[-1]))

    def pushing(self, i: int) -> ForceState:
        """Force i at this frame as its region sees it: its state at t_n; if it is zero there but pushes
        at some substep time of the interval (a force letting go, t_0 included: the first substep starts
        from it), with the magnitude of largest size in the interval, so that it is on."""
        s, m = self.states[i], self.magnitudes[i]
        return s if s.on or not m.any() else s._replace(magnitude=float(m[np.argmax(np.abs(m))]))

    def state(self, i: int, j: int) -> ForceState:
        """Force i at substep time t_j (exactly ``Force.at`` there)."""
        if self.moves[i]:
            return self.forces[i].at(float(self.times[j]))
        return self.states[i]._replace(magnitude=float(self.magnitudes[i][j]))


def _changes(track, times: np.ndarray) -> bool:
    """Whether a track's value differs anywhere at ``times`` from its value at the last of them."""
    if track.frames.size == 1:
        return False
    v = track.at_frames(times)
    return not np.all(v == v[-1])


class FrameLoad:
    """One grid's load over a frame interval at the substep times t_0 .. t_n (`Timeline`), from the
    forces ``members`` (indices into the scene's forces): ``first`` (t_0), ``last`` (t_n), whether it is
    held over the interval, and the loads that end the substeps (``ends``, t_1 .. t_n). The loads at the
    frames themselves are ``ProxyGrid.load`` of the forces there, so one frame's last is bit for bit the
    next one's first; between them a force that only changes its magnitude is that times its load of
    magnitude 1 (no search of the nodes at every substep)."""

    def __init__(self, proxy: ProxyGrid, members: Sequence[int], timeline: Timeline) -> None:
        self.proxy, self.members, self.timeline = proxy, list(members), timeline
        n = timeline.n
        self.first = proxy.load([timeline.state(i, 0) for i in self.members])
        self.held = all(timeline.held(i) for i in self.members)
        self.last = self.first if self.held else proxy.load([timeline.state(i, n) for i in self.members])
        self._units = None
        if not self.held and not any(timeline.moves[i] for i in self.members):
            self._units = [proxy.load([timeline.states[i]._replace(magnitude=1.0)]) for i in self.members]
        self._inner: list[np.ndarray] | None = None  # t_1 .. t_{n-1}, made when first asked for

    def _at(self, j: int) -> np.ndarray:
        tl = self.timeline
        if self._units is None:
            return self.proxy.load([tl.state(i, j) for i in self.members])
        out = np.zeros_like(self.first)
        for i, unit in zip(self.members, self._units, strict=True):
            m = tl.magnitudes[i][j]
            if m != 0:
                out += m * unit
        return out

    def any(self) -> bool:
        """Some node is loaded at some substep time."""
        if self.first.any() or self.last.any():
            return True
        if self.held:
            return False
        if self._units is not None:
            return any(unit.any() and self.timeline.magnitudes[i][1:-1].any()
                       for i, unit in zip(self.members, self._units, strict=True))
        return any(q.any() for q in self._inner_loads())

    def _inner_loads(self) -> list[np.ndarray]:
        if self._inner is None:
            self._inner = [self._at(j) for j in range(1, self.timeline.n)]
        return self._inner

    def ends(self) -> Iterator[np.ndarray]:
        """The loads at t_1 .. t_n, one a substep, made as they are read."""
        if self._inner is not None:
            yield from self._inner
        else:
            for j in range(1, self.timeline.n):
                yield self._at(j)
        yield self.last
