"""The mesh the pipeline runs on: `Mesh`, the loaded arrays and their welded view (loading and saving
are `proxygrid.io.files`: `load_mesh`, `save_mesh`).

Conventions
-----------
vertices : (n, 3) float64, in the order the file was loaded. A file with UVs comes back with its
    vertices split along UV seams (one copy per distinct vertex/UV pair); OBJ vertices that no face
    uses are dropped, PLY vertices are kept as stored (the readers, `proxygrid.io.obj` and
    `proxygrid.io.ply`, load what trimesh with ``process=False`` loads).
faces : (m, 3) int64 triangles into `vertices`. From files, quads are split into (a, b, c),
    (c, d, a) and larger polygons fanned from their first corner; (m, k) arrays are fanned (0, i, i+1).
welded view : the physics runs on the mesh welded by position. ``weld_index`` (n,) maps each loaded
    vertex to its welded vertex, ``welded_vertices`` (w, 3) are the first copies' positions,
    ``welded_faces`` (k, 3) are the faces whose three welded corners are distinct, each repeat of a face
    dropped (``welded_face_index`` says which faces they are); ``Mesh.unweld`` brings welded values back
    to the loaded vertices.

Writing carries the input file's own numbering (``Mesh.layout``, `proxygrid.io.layout`): its
positions (OBJ ``v`` lines, unused ones at rest; the PLY vertex element), its faces as written (quads
and polygons kept, ``vt``/``vn`` per corner) and its UVs, with vertex normals recomputed for the new
shape; a mesh made from arrays is written in its loaded order. Importing this module imports numpy
and scipy only: trimesh is imported when a trimesh object is passed in, pyvista only when a pyvista
object is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .._errors import MeshError
from .._tolerances import NORMAL_MATCH_TOLERANCE
from .._validate import mesh_array, mesh_faces
from .layout import FileLayout, layout_of
from ..topology import face_normals
from .weld import KDTREE_LEAF, kept_faces, weld

__all__ = ["Mesh"]


@dataclass(frozen=True, eq=False, repr=False)
class Mesh:
    """A triangle mesh as loaded, with its welded view for the physics.

    Parameters
    ----------
    vertices : (n, 3) float
        Positions in the loaded order.
    faces : (m, 3) int
        Triangles into `vertices`; (m, k) polygons with k > 3 are fanned into triangles.
    name : str
        File stem, or "mesh".
    source : path or None
        The file it was read from.
    uv : (n, 2) float or None
        Texture coordinates it came with.
    normals : (n, 3) float or None
        Vertex normals it came with.
    layout : FileLayout or None
        How the loaded vertices and triangles sit in the file (`proxygrid.io.layout`): its positions
        (unused ones too), its faces as written; set by the file readers. Written frames carry it.

    Raises
    ------
    MeshError
        Wrong shapes or types, no faces, NaN or inf, face indices out of range.

    Notes
    -----
    Arrays are stored as read-only copies, so the welded view and `kdtree` never go stale.
    Faces that are degenerate after welding (two corners on one welded vertex) are left out of
    `welded_faces`, and so are repeats of a face (the same three welded corners in the same
    winding): only the first copy is kept. A face and its reverse are both kept. The loaded `faces`
    keep them all.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    name: str = "mesh"
    source: Path | None = None
    uv: NDArray[np.float64] | None = None
    normals: NDArray[np.float64] | None = None
    layout: FileLayout | None = None
    _owned: bool = field(default=False, repr=False)  # the readers' fresh arrays: used, not copied
    welded_vertices: NDArray[np.float64] = field(init=False)
    welded_faces: NDArray[np.int64] = field(init=False)

    def __post_init__(self) -> None:
        source = None if self.source is None else Path(self.source)
        label = str(source) if source is not None else str(self.name)
        copy = not self._owned
        vertices = mesh_array(label, "vertices", self.vertices, 3, item="vertex", copy=copy)
        n = len(vertices)
        faces = mesh_faces(label, self.faces, n, copy=copy)
        uv = None if self.uv is None else mesh_array(label, "uv", self.uv, 2, n, copy=copy)
        normals = (
            None if self.normals is None else mesh_array(label, "normals", self.normals, 3, n, copy=copy)
        )
        layout = self.layout
        if layout is not None and len(layout.vertex_of) != n:
            raise MeshError(f"{label}: layout has {len(layout.vertex_of)} loaded vertices, the mesh {n}")
        if layout is not None:
            layout = layout.sharing(vertices, faces)
        weld_index, first, tree = weld(vertices)
        # a mesh without duplicates welds to itself: its welded arrays are its own (read-only) ones
        identity = first is None
        welded_faces_all = faces if identity else weld_index[faces]
        keep = kept_faces(welded_faces_all)
        all_kept = bool(keep.all())
        if identity:
            self.__dict__["kdtree"] = tree  # the weld's tree is the welded vertices' tree
        values = {
            "source": source,
            "name": str(self.name),
            "vertices": vertices,
            "faces": faces,
            "uv": uv,
            "normals": normals,
            "layout": layout,
            "welded_vertices": vertices if identity else vertices[first],
            "welded_faces": welded_faces_all if all_kept else welded_faces_all[keep],
            # the identity maps (a mesh that welds to itself, every face kept) are made only if asked
            # for: at 2.2M vertices they would be 53 MB the pipeline never reads
            "_weld_of": None if identity else weld_index,
            "_kept_of": None if all_kept else np.flatnonzero(keep).astype(np.int64),
        }
        for key, value in values.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, key, value)

    def __repr__(self) -> str:
        extras = "".join(
            f", {what}" for what, arr in (("uv", self.uv), ("normals", self.normals)) if arr is not None
        )
        return (
            f"Mesh({self.name!r}, {len(self.vertices)} vertices ({len(self.welded_vertices)} welded), "
            f"{len(self.faces)} faces{extras}, source={self.source})"
        )

    @cached_property
    def kdtree(self) -> cKDTree:
        """cKDTree over `welded_vertices`, built on first use and kept."""
        return cKDTree(self.welded_vertices, leafsize=KDTREE_LEAF)

    @property
    def welds_to_itself(self) -> bool:
        """True when no two loaded vertices share a position: the welded vertices are the loaded
        ones, in the same order (`weld_index` is the identity)."""
        return self._weld_of is None

    @cached_property
    def weld_index(self) -> NDArray[np.int64]:
        """(n,) int64, read-only: the welded vertex of each loaded vertex."""
        return _read_only(np.arange(len(self.vertices), dtype=np.int64) if self._weld_of is None else self._weld_of)

    @cached_property
    def welded_face_index(self) -> NDArray[np.int64]:
        """(k,) int64, read-only: the loaded face each of `welded_faces` is."""
        return _read_only(np.arange(len(self.faces), dtype=np.int64) if self._kept_of is None else self._kept_of)

    def welded_rows(self, rows: NDArray[np.int64]) -> NDArray[np.int64]:
        """The welded vertices of the loaded vertices ``rows`` (``weld_index[rows]``, without
        making the identity map of a mesh that welds to itself)."""
        return rows if self._weld_of is None else self._weld_of[rows]

    def unweld(self, values_w: ArrayLike) -> NDArray[Any]:
        """Values on the welded vertices, (w, ...) -> the same values on the loaded vertices, (n, ...).

        Raises
        ------
        MeshError
            If the first axis of `values_w` is not the welded vertex count.
        """
        values_w = np.asarray(values_w)
        w = len(self.welded_vertices)
        if values_w.ndim == 0 or values_w.shape[0] != w:
            raise MeshError(
                f"{self._label}: unweld expects values for the {w} welded vertices (first axis {w}), "
                f"got shape {values_w.shape}"
            )
        return values_w.copy() if self._weld_of is None else values_w[self._weld_of]

    @cached_property
    def _smoothing_groups(self) -> tuple[NDArray[np.int64] | None, int]:
        """The smoothing group of each loaded vertex and their count (`compute_normals`): the same for
        every shape, so found once (a frame writer asks for normals every frame). None: each loaded
        vertex is its own group (a mesh that welds to itself, without input normals)."""
        if self.normals is None:
            return self._weld_of, len(self.welded_vertices)
        quantized = np.round(self.normals / NORMAL_MATCH_TOLERANCE).astype(np.int64)
        keys = np.column_stack([self.weld_index, quantized])
        _, groups = np.unique(keys, axis=0, return_inverse=True)
        groups = groups.reshape(-1)
        return groups, int(groups.max()) + 1

    def compute_normals(self, vertices: ArrayLike | None = None) -> NDArray[np.float64]:
        """Unit vertex normals for the shape `vertices` (n, 3) (default: the loaded shape).

        Area-weighted face normals summed per smoothing group: the copies of one welded vertex
        share a normal (so UV seams stay smooth), except copies whose input normals differ by more
        than NORMAL_MATCH_TOLERANCE (a hard edge in the input), which each keep their own. A vertex
        whose faces sum to no area (none, or faces that cancel, like suzanne's two-sided sliver)
        gets its input normal, normalised, or zero.
        """
        verts = self.vertices if vertices is None else self._check_shape(vertices, "vertices")
        groups, n_groups = self._smoothing_groups
        index = (self.faces if groups is None else groups[self.faces]).reshape(-1)
        weights = np.repeat(face_normals(verts, self.faces), 3, axis=0)
        summed = np.column_stack(
            [np.bincount(index, weights=weights[:, k], minlength=n_groups) for k in range(3)]
        )
        if groups is not None:
            summed = summed[groups]
        length = np.linalg.norm(summed, axis=1)
        result = np.zeros_like(summed)
        ok = length > 0
        result[ok] = summed[ok] / length[ok, None]
        if self.normals is not None and not ok.all():
            given = self.normals[~ok]
            given_length = np.linalg.norm(given, axis=1, keepdims=True)
            result[~ok] = np.divide(given, given_length, out=np.zeros_like(given),
                                    where=given_length > 0)
        return result

    def file_vertices(self, vertices: ArrayLike | None = None) -> NDArray[np.float64]:
        """(p, 3) positions in the file's own order (its ``v`` lines or PLY vertex element, unused
        ones at rest) from `vertices` (n, 3) in the loaded order (default: the loaded shape); a
        mesh made from arrays is its own file order."""
        verts = self.vertices if vertices is None else self._check_shape(vertices, "vertices")
        return layout_of(self).file_positions(verts)

    @property
    def _label(self) -> str:
        return str(self.source) if self.source is not None else self.name

    def _check_shape(self, vertices: ArrayLike, what: str, where: str | None = None) -> NDArray:
        where = self._label if where is None else where
        n = len(self.vertices)
        try:
            arr = np.asarray(vertices, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise MeshError(f"{where}: {what} must be ({n}, 3) numbers: {exc}") from None
        if arr.shape != (n, 3):
            hint = ""
            if arr.shape == self.welded_vertices.shape:
                hint = " (these look like welded vertices: pass mesh.unweld(values))"
            raise MeshError(
                f"{where}: {what} must have shape ({n}, 3), the loaded vertex order of "
                f"{self._label}, got {arr.shape}{hint}"
            )
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise MeshError(f"{where}: {what} row {int(np.flatnonzero(bad)[0])} is not finite")
        return arr



def _read_only(arr: NDArray[Any]) -> NDArray[Any]:
    arr.setflags(write=False)
    return arr
