"""USD animated caches: one file holding the rest topology and time-sampled points (usd-core, ``pxr``).

The stage has one ``UsdGeom.Mesh`` at ``/<mesh>/<mesh>`` (the default prim is ``/<mesh>``), in the
input's own numbering (`proxygrid.io.layout`): its positions (unused ones too), its faces as written
(faceVertexCounts, faceVertexIndices: quads and polygons kept), UVs as the ``st`` primvar
(faceVarying with the file's UV index per corner, or per vertex), no subdivision. ``points`` and
``extent`` are time-sampled at the frame numbers; a frame's sample is left out only where the frame
equals both its neighbours, so USD's linear interpolation between samples gives every frame exactly
(first and last always written). The frame range is the frames written, timeCodesPerSecond and
framesPerSecond are the scene's fps, the up axis is Y (as OBJ files and Blender's OBJ importer take
it) and metersPerUnit 1. A ``.usd`` file is binary (crate), a ``.usda`` file text.

pxr is imported when a cache is opened: importing proxygrid does not load it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import atomic as _atomic
from .._errors import MeshError
from .frame_writers import FrameWriter, cache_path
from .layout import layout_of

__all__ = ["UsdCache"]


class UsdCache(FrameWriter):
    """Builds the stage as frames come (one sample held back to see its next frame); ``close`` saves it
    and moves it into place."""

    def __init__(self, out: Path, mesh: Any, entry: Any, **options: Any) -> None:
        super().__init__(out, mesh, entry, **options)
        from pxr import Sdf, Tf, Usd, UsdGeom, Vt

        self._pxr = (Usd, Vt)
        self.path = cache_path(self.out, self.name, entry)
        self.layout = layout = layout_of(mesh)
        self._tmp = _atomic.temp_path(self.path)
        self.stage = stage = Usd.Stage.CreateNew(str(self._tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        stage.SetTimeCodesPerSecond(self.fps)
        stage.SetFramesPerSecond(self.fps)
        prim = Tf.MakeValidIdentifier(self.name)
        stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, f"/{prim}").GetPrim())
        geom = UsdGeom.Mesh.Define(stage, f"/{prim}/{prim}")
        geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(layout.sizes.astype(np.int32)))
        geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(layout.corner_position.astype(np.int32)))
        geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        self.points = geom.CreatePointsAttr()
        self.extent = geom.CreateExtentAttr()
        rest = np.asarray(layout.positions, dtype=np.float32)
        self.points.Set(Vt.Vec3fArray.FromNumpy(rest))
        self.extent.Set(self._extent(rest))
        if mesh.uv is not None:
            primvars = UsdGeom.PrimvarsAPI(geom)
            if layout.has_uv():
                st = primvars.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
                st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(layout.uv_values, dtype=np.float32)))
                st.SetIndices(Vt.IntArray.FromNumpy(layout.corner_uv.astype(np.int32)))
            else:
                st = primvars.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
                uv = np.zeros((len(layout.positions), 2), dtype=np.float32)
                uv[layout.vertex_of] = mesh.uv
                st.Set(Vt.Vec2fArray.FromNumpy(uv))
        self._held: tuple[int, np.ndarray] | None = None  # the last frame, not yet decided
        self._held_same_as_before = False
        self._first: int | None = None
        self.samples = 0

    def _extent(self, points: np.ndarray) -> Any:
        _, Vt = self._pxr
        return Vt.Vec3fArray.FromNumpy(np.stack([points.min(axis=0), points.max(axis=0)]).astype(np.float32))

    def _sample(self, number: int, points: np.ndarray) -> None:
        Usd, Vt = self._pxr
        time = Usd.TimeCode(number)
        self.points.Set(Vt.Vec3fArray.FromNumpy(points), time)
        self.extent.Set(self._extent(points), time)
        self.samples += 1

    def add(self, number: int, vertices: np.ndarray) -> Path:
        verts = self.mesh._check_shape(vertices, "vertices", str(self.path))
        points = self.layout.file_positions(verts).astype(np.float32)
        if self._held is None:  # the first frame: always a sample
            self._first = number
            self._sample(number, points)
            self._held, self._held_same_as_before = (number, points), False
            self._held_written = True
            return self.path
        held_number, held = self._held
        same = bool(np.array_equal(held, points))
        if not self._held_written and not (self._held_same_as_before and same):
            self._sample(held_number, held)
        self._held, self._held_same_as_before, self._held_written = (number, points), same, False
        return self.path

    def close(self) -> list[Path]:
        if self._held is not None and not self._held_written:
            self._sample(*self._held)  # the last frame: always a sample
        last = self._held[0] if self._held is not None else 0
        self.stage.SetStartTimeCode(float(self._first or 0))
        self.stage.SetEndTimeCode(float(last))
        try:
            if not self.stage.GetRootLayer().Save():
                raise OSError(f"USD did not save {self._tmp.name}")
            del self.stage
            _atomic.commit(self._tmp, self.path)
        except (OSError, RuntimeError) as exc:  # pxr raises Tf.ErrorException, a RuntimeError
            self.abort()
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc).splitlines()[0]
            raise MeshError(f"{self.path}: cannot write: {reason}") from None
        self.written = [self.path]
        return self.written

    def abort(self) -> None:
        self._tmp.unlink(missing_ok=True)
