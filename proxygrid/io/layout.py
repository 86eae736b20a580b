"""The file's own numbering: how a loaded mesh's vertices and triangles sit in the file they came from.

The physics runs on the mesh as loaded (split at UV seams, triangulated) and welded; what is written
back carries the file's numbering: its positions (OBJ ``v`` lines, unused ones too; the PLY vertex
element), its faces as written (quads and polygons kept), with their UV and normal indices per
corner. A `FileLayout` is what the readers (`proxygrid.io.obj`, `proxygrid.io.ply`) say about that, and
`layout_of` gives the same description for a mesh made from arrays (its vertices, its triangles).

Conventions
-----------
positions : (p, 3) float64, the file's positions at rest, in the file's order.
vertex_of : (n,) int64, for each loaded vertex the position it is a copy of.
sizes : (f,) int64, corners per face, faces in the file's order.
corner_vertex : (sum(sizes),) int64, the loaded vertex of each corner; ``vertex_of[corner_vertex]``
    is the position index the file wrote there.
corner_uv, corner_normal : (sum(sizes),) int64 or None, the UV (``vt``) and normal (``vn``) index of
    each corner into `uv_values` / `normal_values` (-1: the corner has none).

Nothing here loops in Python over vertices, faces or corners.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["FileLayout", "layout_of"]


@dataclass(frozen=True, eq=False, repr=False)
class FileLayout:
    """How a loaded mesh is numbered in its file (see the module's conventions).

    ``text`` and ``v_lines``/``vn_lines`` are the OBJ reader's: the file's text (line endings and
    continuations normalised) and the 0-based lines that hold ``v`` and ``vn``; the OBJ writer
    rewrites those lines and keeps every other line as written (faces, ``vt``, groups, materials,
    comments). ``uv_per_corner`` says the file gives UVs per corner (OBJ ``vt``, PLY ``texcoord``)
    rather than per position (PLY ``s``, ``t``).
    """

    positions: NDArray[np.float64]
    vertex_of: NDArray[np.int64]
    sizes: NDArray[np.int64]
    corner_vertex: NDArray[np.int64]
    corner_uv: NDArray[np.int64] | None = None
    uv_values: NDArray[np.float64] | None = None
    corner_normal: NDArray[np.int64] | None = None
    normal_values: NDArray[np.float64] | None = None
    uv_per_corner: bool = True
    text: str | None = None
    v_lines: NDArray[np.int64] | None = None
    vn_lines: NDArray[np.int64] | None = None

    def __post_init__(self) -> None:
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    def __repr__(self) -> str:
        return (f"FileLayout({len(self.positions)} positions, {len(self.vertex_of)} loaded vertices, "
                f"{len(self.sizes)} faces, {len(self.corner_vertex)} corners)")

    def sharing(self, vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> FileLayout:
        """The same layout with the arrays that equal the mesh's own (its loaded ``vertices`` and
        triangles ``faces``) made views of those: a file of triangles in the loaded order (a PLY
        without per-corner UVs, an OBJ without ``vt``/``vn`` splits) then costs nothing beside the
        mesh; all-triangle ``sizes`` become a broadcast 3. Bit for bit the same values."""
        changes: dict[str, np.ndarray] = {}
        if _same_bits(self.positions, vertices):
            changes["positions"] = vertices
        if len(self.sizes) == len(faces) and bool((self.sizes == 3).all()):
            changes["sizes"] = np.broadcast_to(np.int64(3), self.sizes.shape)
            corners = faces.reshape(-1)
            if _same_bits(self.corner_vertex, corners):
                for key in ("corner_vertex", "corner_uv", "corner_normal"):
                    value = getattr(self, key)
                    if value is self.corner_vertex or (value is not None and _same_bits(value, corners)):
                        changes[key] = corners
        return replace(self, **changes) if changes else self

    @property
    def corner_position(self) -> NDArray[np.int64]:
        """(c,) the position index of each corner, as the file wrote it."""
        return self.vertex_of[self.corner_vertex]

    def has_uv(self) -> bool:
        """Every corner has a UV."""
        return (self.uv_values is not None and self.corner_uv is not None
                and bool((self.corner_uv >= 0).all()))

    def file_positions(self, vertices: NDArray[np.float64]) -> NDArray[np.float64]:
        """(p, 3) positions in the file's order from `vertices` (n, 3) in the loaded order.

        Positions no loaded vertex comes from (OBJ ``v`` lines no face uses) keep their rest
        position; a position with several loaded copies takes its last copy's (the copies of one
        position move together: the physics runs on the welded mesh).
        """
        out = np.array(self.positions, dtype=np.float64)
        out[self.vertex_of] = vertices
        return out

    def normals_per_index(self, loaded_normals: NDArray[np.float64]) -> NDArray[np.float64]:
        """(k, 3) one unit normal per ``normal_values`` row from the loaded vertices' normals (n, 3):
        the normalised mean over the corners that use the row; rows no corner uses keep the file's."""
        values = np.array(self.normal_values, dtype=np.float64)
        used = self.corner_normal >= 0
        index = self.corner_normal[used]
        vectors = loaded_normals[self.corner_vertex[used]]
        summed = np.column_stack([np.bincount(index, weights=vectors[:, k], minlength=len(values))
                                  for k in range(3)])
        length = np.linalg.norm(summed, axis=1)
        ok = length > 0
        values[ok] = summed[ok] / length[ok, None]
        return values

    def position_normals(self, loaded_normals: NDArray[np.float64]) -> NDArray[np.float64]:
        """(p, 3) one unit normal per position: the normalised mean of its loaded copies' normals
        (a position no face uses gets zero)."""
        p = len(self.positions)
        summed = np.column_stack([np.bincount(self.vertex_of, weights=loaded_normals[:, k], minlength=p)
                                  for k in range(3)])
        length = np.linalg.norm(summed, axis=1, keepdims=True)
        return np.divide(summed, length, out=np.zeros_like(summed), where=length > 0)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    if a is b:
        return True
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    return np.array_equal(np.ascontiguousarray(a).view(np.uint8), np.ascontiguousarray(b).view(np.uint8))


class LoadedArrays(Protocol):
    """What `layout_of` reads of a mesh (a `proxygrid.io.mesh.Mesh`)."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    uv: NDArray[np.float64] | None
    normals: NDArray[np.float64] | None
    layout: FileLayout | None


def layout_of(mesh: LoadedArrays) -> FileLayout:
    """The mesh's `FileLayout`: the one its file gave, or, for a mesh made from arrays, its own
    vertices as positions and its triangles as faces (UVs and normals per vertex)."""
    layout = getattr(mesh, "layout", None)
    if layout is not None:
        return layout
    n = len(mesh.vertices)
    corners = np.asarray(mesh.faces, dtype=np.int64).ravel()
    return FileLayout(
        positions=mesh.vertices,
        vertex_of=np.arange(n, dtype=np.int64),
        sizes=np.full(len(mesh.faces), 3, dtype=np.int64),
        corner_vertex=corners,
        corner_uv=None if mesh.uv is None else corners,
        uv_values=mesh.uv,
        corner_normal=None if mesh.normals is None else corners,
        normal_values=mesh.normals,
        uv_per_corner=False,
    )
