"""The mesh the pipeline runs on: `Mesh` (the loaded arrays and their welded view), `load_mesh` (from
an OBJ or PLY file, a trimesh or pyvista object or a (vertices, faces) pair) and `save_mesh` (a
deformed copy, written exactly and atomically).

Conventions
-----------
vertices : (n, 3) float64, in the order the file was loaded. A file with UVs comes back with its
    vertices split along UV seams (one copy per distinct vertex/UV pair); OBJ vertices that no face
    uses are dropped, PLY vertices are kept as stored (the readers, `proxygrid.obj` and
    `proxygrid.ply`, load what trimesh with ``process=False`` loads).
faces : (m, 3) int64 triangles into `vertices`. From files, quads are split into (a, b, c),
    (c, d, a) and larger polygons fanned from their first corner; (m, k) arrays are fanned (0, i, i+1).
welded view : the physics runs on the mesh welded by position. ``weld_index`` (n,) maps each loaded
    vertex to its welded vertex, ``welded_vertices`` (w, 3) are the first copies' positions,
    ``welded_faces`` (k, 3) are the faces whose three welded corners are distinct, each repeat of a face
    dropped (``welded_face_index`` says which faces they are); ``Mesh.unweld`` brings welded values back
    to the loaded vertices.

Writing carries the input file's own numbering (``Mesh.layout``, `proxygrid.layout`): its
positions (OBJ ``v`` lines, unused ones at rest; the PLY vertex element), its faces as written (quads
and polygons kept, ``vt``/``vn`` per corner) and its UVs, with vertex normals recomputed for the new
shape; a mesh made from arrays is written in its loaded order. Importing this module imports numpy
and scipy only: trimesh is imported when a trimesh object is passed in, pyvista only when a pyvista
object is.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import _atomic, obj, ply
from ._errors import MeshError
from ._tolerances import NORMAL_MATCH_TOLERANCE
from ._validate import mesh_array, mesh_faces
from .layout import FileLayout, layout_of
from .topology import face_normals
from .weld import KDTREE_LEAF, kept_faces, weld

if TYPE_CHECKING:
    import trimesh

__all__ = ["MESH_SUFFIXES", "Mesh", "load_mesh", "save_mesh"]

#: File types read and written (by `proxygrid.obj` and `proxygrid.ply`).
MESH_SUFFIXES = (".obj", ".ply")

MeshLike = Any  # str | os.PathLike | Mesh | trimesh.Trimesh | pyvista.PolyData | (vertices, faces)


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
        How the loaded vertices and triangles sit in the file (`proxygrid.layout`): its positions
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


# ----------------------------------------------------------------------------------------------
# loading


def load_mesh(source: MeshLike, *, name: str | None = None) -> Mesh:
    """Read or convert a triangle mesh.

    Parameters
    ----------
    source : str or os.PathLike, Mesh, trimesh.Trimesh, trimesh.Scene, pyvista.PolyData or
        (vertices, faces)
        An OBJ or PLY file (ASCII or binary), or a mesh in memory. A Mesh is returned as is.
    name : str, optional
        Name for the mesh (default: the file stem, or "mesh").

    Returns
    -------
    Mesh

    Raises
    ------
    MeshError
        Missing, empty, unreadable or truncated file, unknown file type, not a mesh, no faces,
        NaN or inf, face indices out of range, wrong types. The message names the file.
    """
    if isinstance(source, Mesh):
        return source
    if isinstance(source, (str, os.PathLike)):
        return _load_file(Path(source), name)
    if _from_package(source, "trimesh"):
        return _from_trimesh(source, name)
    if _from_package(source, "pyvista"):
        return _from_pyvista(source, name or "mesh")
    if isinstance(source, (tuple, list)) and len(source) == 2:
        vertices, faces = source
        return Mesh(vertices, faces, name=name or "mesh")
    raise MeshError(
        f"{name or 'mesh'}: load_mesh expects a path, a Mesh, a trimesh.Trimesh, a pyvista.PolyData "
        f"or a (vertices, faces) pair, got {type(source).__name__}"
    )


def _from_package(value: Any, package: str) -> bool:
    """Whether value's class comes from `package`, without importing it."""
    return any(
        (getattr(cls, "__module__", "") or "").split(".")[0] == package for cls in type(value).__mro__
    )


def _load_file(path: Path, name: str | None) -> Mesh:
    """A Mesh from an OBJ or PLY file, read by `proxygrid.obj` or `proxygrid.ply`."""
    label = str(path)
    suffix = path.suffix.lower()
    if not path.exists():
        raise MeshError(f"{label}: no such file")
    if path.is_dir():
        raise MeshError(f"{label}: is a directory, not a mesh file")
    if suffix not in MESH_SUFFIXES:
        raise MeshError(
            f"{label}: unknown mesh file type {path.suffix or '(no extension)'!r}; "
            f"load_mesh reads {', '.join(MESH_SUFFIXES)}"
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MeshError(f"{label}: cannot read: {exc.strerror or exc}") from None
    if not data.strip():
        raise MeshError(f"{label}: the file is empty")
    read = obj.read_obj if suffix == ".obj" else ply.read_ply
    arrays = read(label, data)
    del data  # the file's bytes go before the mesh is made (the reader's arrays own their memory)
    return Mesh(arrays.vertices, arrays.faces, name=name or path.stem, source=path.resolve(),
                uv=arrays.uv, normals=arrays.normals, layout=arrays.layout, _owned=True)


def _from_trimesh(source: Any, name: str | None) -> Mesh:
    """A Mesh from a trimesh.Trimesh or trimesh.Scene (its triangle meshes joined)."""
    import trimesh  # only here: importing proxygrid must not load trimesh

    if not isinstance(source, (trimesh.Trimesh, trimesh.Scene)):
        raise MeshError(
            f"{name or 'mesh'}: expected a trimesh.Trimesh or trimesh.Scene, got "
            f"{type(source).__name__}"
        )
    # where it came from: trimesh 4 keeps a LoadSource, older versions only metadata
    file_path = getattr(getattr(source, "source", None), "file_path", None)
    meta = source.metadata if isinstance(source.metadata, dict) else {}
    stem = file_path or meta.get("file_name") or meta.get("name") or "mesh"
    label = name or Path(str(stem)).stem
    geoms = [source] if isinstance(source, trimesh.Trimesh) else _scene_meshes(source)
    if not geoms:
        raise MeshError(f"{label}: the trimesh scene holds no triangle mesh")
    vertices, faces, uv, normals = _join_trimeshes(geoms)
    return Mesh(vertices, faces, name=label, uv=uv, normals=normals,
                source=None if file_path is None else Path(file_path))


def _scene_meshes(scene: trimesh.Scene) -> list[trimesh.Trimesh]:
    """The triangle meshes of a scene, in its order (OBJ and PLY carry no transforms)."""
    import trimesh

    return [g for g in scene.geometry.values() if isinstance(g, trimesh.Trimesh) and len(g.faces)]


def _join_trimeshes(geoms: list[trimesh.Trimesh]) -> tuple[NDArray, NDArray, NDArray | None,
                                                           NDArray | None]:
    """Vertices, faces, UVs (if every piece has them) and normals (likewise) of several meshes."""
    vertices, faces, uvs, normals = [], [], [], []
    offset = 0
    for g in geoms:
        v = np.asarray(g.vertices)
        f = np.asarray(g.faces)
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
        uv = getattr(g.visual, "uv", None)
        uvs.append(np.asarray(uv) if uv is not None and np.shape(uv) == (len(v), 2) else None)
        # trimesh keeps the normals a mesh was made with in its cache (and has no public way to tell
        # them from computed ones); asking g.vertex_normals otherwise would compute new ones, which
        # we do not want to report as "came with"
        has_normals = "vertex_normals" in g._cache
        normals.append(np.asarray(g.vertex_normals) if has_normals else None)
    uv_all = None if any(u is None for u in uvs) else np.concatenate(uvs)
    n_all = None if any(n is None for n in normals) else np.concatenate(normals)
    return np.concatenate(vertices), np.concatenate(faces), uv_all, n_all


def _from_pyvista(poly: Any, name: str) -> Mesh:
    """A Mesh from a pyvista.PolyData (triangulated if it is not all triangles)."""
    import pyvista  # only here: importing proxygrid must not load vtk

    if not isinstance(poly, pyvista.PolyData):
        raise MeshError(
            f"{name}: expected a pyvista.PolyData, got {type(poly).__name__} "
            "(call .extract_surface() first)"
        )
    tri = poly if poly.n_cells and poly.is_all_triangles else poly.triangulate()
    faces = np.asarray(tri.faces).reshape(-1, 4)
    if len(faces) == 0:
        raise MeshError(f"{name}: the PolyData has no faces")
    uv = tri.active_texture_coordinates
    normals = tri.point_data.active_normals
    return Mesh(
        np.asarray(tri.points, dtype=np.float64),
        faces[:, 1:],
        name=name,
        uv=None if uv is None else np.asarray(uv, dtype=np.float64),
        normals=None if normals is None else np.asarray(normals, dtype=np.float64),
    )


# ----------------------------------------------------------------------------------------------
# saving


def save_mesh(
    path: str | os.PathLike,
    mesh: MeshLike,
    vertices: ArrayLike | None = None,
    *,
    encoding: Literal["ascii", "binary"] | None = None,
    overwrite_source: bool = False,
) -> Path:
    """Write `mesh` with new vertex positions to an OBJ or PLY file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; .obj or .ply.
    mesh : Mesh (or anything `load_mesh` accepts)
        Gives the vertex count and order, faces and UVs.
    vertices : (n, 3) float, optional
        New positions in the loaded vertex order (default: the mesh's own).
    encoding : {"ascii", "binary"}, optional
        PLY only (default "binary"); OBJ is always ASCII. Coordinates are written exactly either
        way (shortest round-trip decimal in ASCII, float64 in binary).
    overwrite_source : bool
        Allow writing over the file the mesh was read from (refused otherwise).

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    MeshError
        Unknown extension, wrong vertex shape, NaN or inf, target is the mesh's source, the
        directory is missing or cannot be written.

    Notes
    -----
    Vertex normals are recomputed for the new shape (`Mesh.compute_normals`). The file is written
    to a temporary file in the same directory and moved over `path` with os.replace; the temporary
    file is removed if anything fails; a symlink is written through, a device or FIFO in place. A
    mesh read from a file is written in that file's own numbering (`proxygrid.layout`): an OBJ
    source's text with its ``v`` and ``vn`` lines rewritten, a PLY with its vertex element and
    polygons; `vertices` is still given in the loaded order.
    """
    target = Path(path)
    label = str(target)
    suffix = _output_type(target, encoding)
    mesh = load_mesh(mesh)
    verts = mesh.vertices if vertices is None else mesh._check_shape(vertices, "vertices", label)
    if not overwrite_source and mesh.source is not None and _same_file(target, mesh.source):
        raise MeshError(
            f"{label}: refusing to overwrite the mesh's source file; write elsewhere or pass "
            "overwrite_source=True"
        )
    if not target.parent.is_dir():
        raise MeshError(f"{label}: the directory {target.parent} does not exist")
    if target.is_dir():
        raise MeshError(f"{label}: is a directory")
    normals = mesh.compute_normals(verts)

    def write(fh: IO[bytes]) -> None:
        if suffix == ".obj":
            obj.write_obj(fh, mesh, verts, normals)
        else:
            ply.write_ply(fh, mesh, verts, normals, binary=None if encoding is None else encoding == "binary")

    try:
        _atomic.write_atomic(target, write)
    except OSError as exc:
        raise MeshError(f"{label}: cannot write: {exc.strerror or exc}") from None
    return target


def _output_type(target: Path, encoding: str | None) -> str:
    """The suffix of `target`, checked against the file types and `encoding`."""
    label = str(target)
    suffix = target.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(
            f"{label}: unknown mesh file type {target.suffix or '(no extension)'!r}; "
            f"save_mesh writes {', '.join(MESH_SUFFIXES)}"
        )
    if encoding not in (None, "ascii", "binary"):
        raise MeshError(f"{label}: encoding must be 'ascii' or 'binary', got {encoding!r}")
    if suffix == ".obj" and encoding == "binary":
        raise MeshError(f"{label}: OBJ is a text format; encoding='binary' is for PLY")
    return suffix


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False

