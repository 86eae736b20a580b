"""Mesh I/O: read OBJ and PLY (or an in-memory mesh) into a `Mesh`, write a deformed copy back.

Conventions
-----------
vertices : (n, 3) float64, in the order the file was loaded (trimesh, ``process=False``). A file with
    UVs comes back with its vertices split along UV seams (one copy per distinct vertex/UV pair); OBJ
    vertices that no face uses are dropped (trimesh does that), PLY vertices are kept as stored.
faces : (m, 3) int64 triangles into `vertices`. From files, trimesh splits quads into (a, b, c),
    (c, d, a) and fans larger polygons from their first corner; (m, k) arrays are fanned (0, i, i+1).
welded view : the physics runs on the mesh welded by position. ``weld_index`` (n,) maps each loaded
    vertex to its welded vertex, ``welded_vertices`` (w, 3) are the first copies' positions,
    ``welded_faces`` (k, 3) are the faces whose three welded corners are distinct, each repeat of a face
    dropped (``welded_face_index`` says which faces they are); ``Mesh.unweld`` brings welded values back
    to the loaded vertices.

Writing keeps the loaded vertex count and order, the faces and the UVs, and recomputes vertex normals
for the new shape. Importing this module imports numpy and scipy only: trimesh is imported when a
file or a trimesh object is loaded, pyvista only when a pyvista object is passed in.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ._errors import MeshError

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "MESH_SUFFIXES",
    "NORMAL_MATCH_TOLERANCE",
    "WELD_TOLERANCE",
    "Mesh",
    "load_mesh",
    "save_mesh",
]

#: Vertices closer than this times the bounding-box diagonal are welded into one.
WELD_TOLERANCE = 1e-12
#: Two copies of a welded vertex whose input normals agree to this (per component) share one
#: recomputed normal on save; copies whose normals differ more (a hard edge) keep their own.
NORMAL_MATCH_TOLERANCE = 1e-6
#: File types read and written.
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
    weld_index: NDArray[np.int64] = field(init=False)
    welded_vertices: NDArray[np.float64] = field(init=False)
    welded_faces: NDArray[np.int64] = field(init=False)
    welded_face_index: NDArray[np.int64] = field(init=False)

    def __post_init__(self) -> None:
        source = None if self.source is None else Path(self.source)
        label = str(source) if source is not None else str(self.name)
        vertices = _vertex_array(label, "vertices", self.vertices, 3, item="vertex")
        n = len(vertices)
        faces = _face_array(label, self.faces, n)
        uv = None if self.uv is None else _vertex_array(label, "uv", self.uv, 2, n)
        normals = (
            None if self.normals is None else _vertex_array(label, "normals", self.normals, 3, n)
        )
        weld_index, first = _weld(vertices)
        welded_faces_all = weld_index[faces]
        keep = (
            (welded_faces_all[:, 0] != welded_faces_all[:, 1])
            & (welded_faces_all[:, 1] != welded_faces_all[:, 2])
            & (welded_faces_all[:, 2] != welded_faces_all[:, 0])
        )
        # a face repeated on the same three welded corners in the same winding counts once: copies
        # would make every edge of it non-manifold and cut the surface apart there (a face and its
        # reverse, a two-sided sliver, are both kept)
        if keep.any():
            kept = welded_faces_all[keep]
            corners = np.take_along_axis(
                kept, (np.argmin(kept, axis=1)[:, None] + np.arange(3)) % 3, axis=1
            )
            _, first_copy = np.unique(corners, axis=0, return_index=True)
            unique = np.zeros(int(keep.sum()), dtype=bool)
            unique[first_copy] = True
            keep[np.flatnonzero(keep)[~unique]] = False
        values = {
            "source": source,
            "name": str(self.name),
            "vertices": vertices,
            "faces": faces,
            "uv": uv,
            "normals": normals,
            "weld_index": weld_index,
            "welded_vertices": vertices[first],
            "welded_faces": welded_faces_all[keep],
            "welded_face_index": np.flatnonzero(keep).astype(np.int64),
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
        return cKDTree(self.welded_vertices)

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
        return values_w[self.weld_index]

    def compute_normals(self, vertices: ArrayLike | None = None) -> NDArray[np.float64]:
        """Unit vertex normals for the shape `vertices` (n, 3) (default: the loaded shape).

        Area-weighted face normals summed per smoothing group: the copies of one welded vertex
        share a normal (so UV seams stay smooth), except copies whose input normals differ by more
        than NORMAL_MATCH_TOLERANCE (a hard edge in the input), which each keep their own. A vertex
        whose faces sum to no area (none, or faces that cancel, like suzanne's two-sided sliver)
        gets its input normal, normalised, or zero.
        """
        verts = self.vertices if vertices is None else self._check_shape(vertices, "vertices")
        if self.normals is None:
            groups, n_groups = self.weld_index, len(self.welded_vertices)
        else:
            quantized = np.round(self.normals / NORMAL_MATCH_TOLERANCE).astype(np.int64)
            keys = np.column_stack([self.weld_index, quantized])
            _, groups = np.unique(keys, axis=0, return_inverse=True)
            groups = groups.reshape(-1)
            n_groups = int(groups.max()) + 1
        corners = verts[self.faces]
        face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        index = groups[self.faces].reshape(-1)
        weights = np.repeat(face_normals, 3, axis=0)
        summed = np.column_stack(
            [np.bincount(index, weights=weights[:, k], minlength=n_groups) for k in range(3)]
        )[groups]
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
        import trimesh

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
    if _from_package(source, "pyvista"):
        return _from_pyvista(source, name or "mesh")
    if isinstance(source, (tuple, list)) and len(source) == 2:
        vertices, faces = source
        return Mesh(vertices, faces, name=name or "mesh")
    raise MeshError(
        f"{name or 'mesh'}: load_mesh expects a path, a Mesh, a trimesh.Trimesh, a pyvista.PolyData "
        f"or a (vertices, faces) pair, got {type(source).__name__}"
    )


def _from_package(obj: Any, package: str) -> bool:
    """Whether obj's class comes from `package`, without importing it."""
    return any(
        (getattr(cls, "__module__", "") or "").split(".")[0] == package for cls in type(obj).__mro__
    )


def _load_file(path: Path, name: str | None) -> Mesh:
    import trimesh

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

    if suffix == ".obj":
        text = _obj_text(data)
        expected_faces = _obj_quick_check(text)
        if expected_faces is None:  # something is off: find it and say where, or go on
            expected_faces = _obj_diagnose(label, text)
        kwargs: dict[str, Any] = {"skip_materials": True}
    else:
        header = _ply_header(label, data)
        if header.ascii:
            _check_ply_ascii(label, data, header)
        # per-corner texcoords need trimesh to split vertices along seams; otherwise keep the
        # stored vertex order exactly (fix_texture would reorder and drop unused vertices)
        kwargs = {"fix_texture": header.face_texcoord}
        expected_faces = None

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scene = trimesh.load_scene(str(path), file_type=suffix[1:], process=False, **kwargs)
    except Exception as exc:  # trimesh raises anything from IndexError to KeyError on bad files
        if suffix == ".obj":
            _obj_diagnose(label, text)
        if suffix == ".ply" and not header.ascii:
            _diagnose_binary_ply(label, data, header)
        raise MeshError(f"{label}: {_explain_trimesh_error(suffix, exc)}") from None

    geoms = _scene_meshes(scene)
    if not geoms:
        if any(len(getattr(g, "vertices", ())) for g in scene.geometry.values()):
            raise MeshError(f"{label}: the file has vertices but no faces")
        raise MeshError(f"{label}: not a mesh: no vertices and faces found")
    vertices, faces, uv, normals = _join_trimeshes(geoms)
    if suffix == ".ply":
        uv = _check_ply_result(label, header, geoms[0], vertices, uv)
    elif (
        vertices.ndim != 2
        or vertices.shape[1] != 3
        or not np.isfinite(vertices).all()
        or len(faces) != expected_faces
    ):
        _obj_diagnose(label, text)  # names the line if it can; else the checks below speak
        if len(faces) != expected_faces:
            raise MeshError(
                f"{label}: trimesh read {len(faces)} triangles, but the file's faces make "
                f"{expected_faces}"
            )
    if len(faces) == 0:
        raise MeshError(f"{label}: the file has vertices but no faces")
    # check here too, so that messages name the file as given and count in the file's terms
    vertices = _vertex_array(label, "vertices", vertices, 3, item="vertex")
    _face_array(label, faces, len(vertices), owner="the file")
    return Mesh(vertices, faces, name=name or path.stem, source=path.resolve(), uv=uv,
                normals=normals)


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
        # trimesh keeps normals read from the file in its cache; asking g.vertex_normals when
        # they are not there would compute new ones, which we do not want to report as "came with"
        has_normals = "vertex_normals" in g._cache
        normals.append(np.asarray(g.vertex_normals) if has_normals else None)
    uv_all = None if any(u is None for u in uvs) else np.concatenate(uvs)
    n_all = None if any(n is None for n in normals) else np.concatenate(normals)
    return np.concatenate(vertices), np.concatenate(faces), uv_all, n_all


def _from_pyvista(poly: Any, name: str) -> Mesh:
    import pyvista  # only here: importing proxygrid.meshio must not load vtk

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
# validation


def _vertex_array(
    label: str, what: str, values: Any, k: int, n: int | None = None, item: str | None = None
) -> NDArray:
    """values as a C-contiguous (n, k) float64 copy, finite; a MeshError naming `label` if not."""
    rows = "n" if n is None else str(n)
    try:
        arr = np.array(values, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError):
        raise MeshError(
            f"{label}: {what} must be a ({rows}, {k}) array of numbers, got {type(values).__name__}"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != k or (n is not None and len(arr) != n):
        raise MeshError(f"{label}: {what} must have shape ({rows}, {k}), got {arr.shape}")
    if n is None and len(arr) == 0:
        raise MeshError(f"{label}: the mesh has no vertices")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(
            f"{label}: {item or what + ' row'} {i} is not finite ({', '.join(map(str, arr[i]))});"
            f" {int(bad.sum())} of {len(arr)} have NaN or inf"
        )
    return arr


def _face_array(label: str, values: Any, n: int, owner: str = "the mesh") -> NDArray[np.int64]:
    """values as (m, 3) int64 triangles into n vertices ((m, k) polygons fanned (0, i, i + 1))."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError):
        arr = np.asarray(None)
    if arr.dtype == object or not (arr.size == 0 or np.issubdtype(arr.dtype, np.integer)):
        raise MeshError(
            f"{label}: faces must be an (m, 3) array of integer vertex indices, got "
            f"{type(values).__name__} of {arr.dtype}"
        )
    if arr.size == 0:
        raise MeshError(f"{label}: the mesh has no faces")
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise MeshError(f"{label}: faces must have shape (m, 3), got {arr.shape}")
    arr = arr.astype(np.int64)
    bad = (arr < 0) | (arr >= n)
    if bad.any():
        face, corner = np.argwhere(bad)[0]
        raise MeshError(
            f"{label}: face {face} refers to vertex {arr[face, corner]}, but {owner} has {n} "
            f"vertices ({int(bad.any(axis=1).sum())} of {len(arr)} faces are out of range)"
        )
    if arr.shape[1] > 3:
        k = arr.shape[1]
        arr = np.stack(
            [np.column_stack([arr[:, 0], arr[:, i], arr[:, i + 1]]) for i in range(1, k - 1)],
            axis=1,
        ).reshape(-1, 3)
    return np.ascontiguousarray(arr)


def _weld(vertices: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Weld by position: (weld_index (n,), index of each welded vertex's first copy (w,)).

    Vertices within WELD_TOLERANCE * bbox diagonal are joined (transitively); welded vertices are
    numbered in order of their first copy, so a mesh without duplicates welds to itself.
    """
    n = len(vertices)
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    radius = WELD_TOLERANCE * diagonal
    pairs = cKDTree(vertices).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        identity = np.arange(n, dtype=np.int64)
        return identity, identity.copy()
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.reshape(-1)].astype(np.int64), first[order].astype(np.int64)


# ---- OBJ

_OBJ_NAMES = {
    "v": ("vertex", "vertices"),
    "vt": ("texture coordinate", "texture coordinates"),
    "vn": ("normal", "normals"),
}


def _obj_text(data: bytes) -> str:
    """The OBJ text as trimesh reads it: newlines normalised, continuation lines joined."""
    text = data.decode("utf-8", errors="replace").lstrip("\ufeff")
    return text.replace("\r\n", "\n").replace("\r", "\n").replace("\\\n", "")


def _obj_quick_check(text: str) -> int | None:
    """Vectorized check of the face lines; the triangle count, or None if anything looks off.

    trimesh silently reads index 0 as vertex 1, drops UVs or normals whose index is out of range
    and raises without naming a line; this looks for all that in one pass. Negative (relative)
    indices go to the line-by-line `_obj_diagnose`, as does anything suspicious.
    """
    keys = re.findall(r"^[ \t]*(v[tn]?)[ \t]", text, re.M)
    counts = [keys.count(key) for key in ("v", "vt", "vn")]
    rests = re.findall(r"^[ \t]*f[ \t]+([^\n]*)", text, re.M)
    if counts[0] == 0 or not rests:
        return None
    joined = "\n".join(rests)
    chars = np.frombuffer(joined.encode("utf-8"), dtype=np.uint8)
    space = np.isin(chars, np.frombuffer(b" \t\n\v\f", dtype=np.uint8))
    starts = ~space & np.concatenate([[True], space[:-1]])
    line = np.cumsum(chars == ord("\n"))
    corners = np.bincount(line[starts], minlength=len(rests))
    if corners.min() < 3:
        return None
    parts = [re.sub(r"/\S*", "", joined)]
    if "/" in joined:
        parts.append(" ".join(re.findall(r"(?<!\S)[^\s/]*/([^\s/]+)", joined)))
        parts.append(" ".join(re.findall(r"(?<!\S)[^\s/]*/[^\s/]*/([^\s/]+)", joined)))
    for i, part in enumerate(parts):
        try:
            index = np.fromstring(part, sep=" ", dtype=np.int64)
        except ValueError:
            return None
        if i == 0 and len(index) != corners.sum():
            return None
        if len(index) and (index.min() < 1 or index.max() > counts[i]):
            return None
    return int((corners - 2).sum())


_OBJ_NAMES = {
    "v": ("vertex", "vertices"),
    "vt": ("texture coordinate", "texture coordinates"),
    "vn": ("normal", "normals"),
}


def _obj_diagnose(label: str, text: str) -> int:
    """Line-by-line check of an OBJ: raise a MeshError naming the line of the first problem
    (a non-number, NaN or inf, a short vertex, a face with < 3 corners, an index 0 or out of
    range); return the triangle count if there is none."""
    counts = {"v": 0, "vt": 0, "vn": 0}
    kinds = ("v", "vt", "vn")
    need = {"v": 3, "vt": 1, "vn": 3}
    faces: list[tuple[int, int, list[str], tuple[int, int, int]]] = []
    for lineno, line in enumerate(text.split("\n"), start=1):
        tokens = line.split()
        if not tokens:
            continue
        key = tokens[0]
        if key in counts:
            values = tokens[1 : 1 + need[key]] if key != "vt" else tokens[1:3]
            if len(values) < need[key]:
                raise MeshError(
                    f"{label}: line {lineno}: {key!r} needs {need[key]} numbers, got "
                    f"{line.strip()!r}"
                )
            for tok in values:
                try:
                    number = float(tok)
                except ValueError:
                    raise MeshError(
                        f"{label}: line {lineno}: {tok!r} is not a number ({line.strip()!r})"
                    ) from None
                if not np.isfinite(number):
                    raise MeshError(f"{label}: line {lineno}: {key} has a non-finite value {tok!r}")
            counts[key] += 1
        elif key == "f":
            so_far = (counts["v"], counts["vt"], counts["vn"])
            faces.append((lineno, len(faces) + 1, tokens[1:], so_far))
    if counts["v"] == 0 and not faces:
        raise MeshError(f"{label}: not an OBJ mesh: no vertex ('v') or face ('f') lines")
    if not faces:
        raise MeshError(f"{label}: the file has {counts['v']} vertices but no faces")
    totals = (counts["v"], counts["vt"], counts["vn"])
    triangles = 0
    for lineno, number, corners, so_far in faces:
        if len(corners) < 3:
            raise MeshError(
                f"{label}: face {number} (line {lineno}) has {len(corners)} corners; a face needs 3"
            )
        triangles += len(corners) - 2
        for corner in corners:
            parts = corner.split("/")
            if len(parts) > 3 or parts[0] == "":
                raise MeshError(f"{label}: face {number} (line {lineno}): bad corner {corner!r}")
            for kind, part, total, current in zip(kinds, parts, totals, so_far, strict=False):
                if part == "":
                    continue
                try:
                    index = int(part)
                except ValueError:
                    raise MeshError(
                        f"{label}: face {number} (line {lineno}): {part!r} is not an index "
                        f"(in {corner!r})"
                    ) from None
                what, whats = _OBJ_NAMES[kind]
                if index == 0:
                    raise MeshError(
                        f"{label}: face {number} (line {lineno}) refers to {what} 0; OBJ counts "
                        "from 1"
                    )
                if index > total or (index < 0 and -index > current):
                    have = total if index > 0 else current
                    raise MeshError(
                        f"{label}: face {number} (line {lineno}) refers to {what} {index}, but "
                        f"the file has {have} {whats}"
                    )
    return triangles


# ---- PLY


@dataclass(frozen=True)
class _PlyHeader:
    ascii: bool
    size: int  # bytes of header
    elements: list[tuple[str, int, list[tuple[str, str]]]]  # name, count, [(prop, type)]

    def count(self, name: str) -> int:
        return next((c for e, c, _ in self.elements if e == name), 0)

    @property
    def face_texcoord(self) -> bool:
        return any(
            p == "texcoord" for e, _, props in self.elements if e == "face" for p, _ in props
        )


def _ply_header(label: str, data: bytes) -> _PlyHeader:
    if not data.startswith(b"ply"):
        raise MeshError(f"{label}: not a PLY file (it does not start with 'ply')")
    end = data.find(b"end_header")
    if end < 0:
        raise MeshError(f"{label}: the PLY header is incomplete (no 'end_header')")
    stop = data.find(b"\n", end)
    size = len(data) if stop < 0 else stop + 1
    lines = data[:end].decode("ascii", errors="replace").splitlines()
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for line in lines[1:]:
        tokens = line.split()
        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format" and len(tokens) >= 2:
            fmt = tokens[1]
        elif tokens[0] == "element" and len(tokens) == 3:
            try:
                elements.append((tokens[1], int(tokens[2]), []))
            except ValueError:
                raise MeshError(f"{label}: bad PLY header line {line.strip()!r}") from None
        elif tokens[0] == "property" and elements and len(tokens) >= 3:
            elements[-1][2].append((tokens[-1], " ".join(tokens[1:-1])))
        elif tokens[0] in ("element", "property"):
            raise MeshError(f"{label}: bad PLY header line {line.strip()!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshError(f"{label}: unknown PLY format {fmt!r}")
    vertex_props = next((p for e, _, p in elements if e == "vertex"), [])
    if not {"x", "y", "z"} <= {name for name, _ in vertex_props}:
        raise MeshError(f"{label}: the PLY header declares no vertex x, y, z properties")
    return _PlyHeader(fmt == "ascii", size, elements)


def _check_ply_ascii(label: str, data: bytes, header: _PlyHeader) -> None:
    """Line and token counts and numbers of an ASCII PLY against its header (trimesh reads a
    truncated ASCII PLY without complaint and names no line when a value is not a number)."""
    lines = [ln for ln in data[header.size :].decode("utf-8", errors="replace").splitlines()
             if ln.strip()]
    expected = sum(count for _, count, _ in header.elements)
    if len(lines) < expected:
        raise MeshError(
            f"{label}: the PLY is truncated: its header declares {expected} data lines "
            f"({_describe(header)}), the file has {len(lines)}"
        )
    if len(lines) > expected:
        raise MeshError(
            f"{label}: the PLY has {len(lines) - expected} data lines more than its header "
            f"declares ({_describe(header)})"
        )
    start = 0
    for name, count, props in header.elements:
        block = lines[start : start + count]
        first_line = start
        start += count
        tokens = [ln.split() for ln in block]
        try:
            np.array([t for row in tokens for t in row], dtype=np.float64)
        except ValueError:
            for i, row in enumerate(tokens):
                for tok in row:
                    try:
                        float(tok)
                    except ValueError:
                        raise MeshError(
                            f"{label}: {name} {i} (data line {first_line + i + 1}): {tok!r} is "
                            "not a number"
                        ) from None
        lists = [p for p, t in props if t.startswith("list")]
        widths = np.array([len(row) for row in tokens])
        if not lists:
            bad = np.flatnonzero(widths != len(props))
            if len(bad):
                i = int(bad[0])
                raise MeshError(
                    f"{label}: {name} {i} (data line {first_line + i + 1}) has {widths[i]} values, "
                    f"the header declares {len(props)} properties"
                )
        elif len(props) == 1:
            declared = np.array([int(float(row[0])) for row in tokens])
            bad = np.flatnonzero(widths != declared + 1)
            if len(bad):
                i = int(bad[0])
                raise MeshError(
                    f"{label}: {name} {i} (data line {first_line + i + 1}) says it has "
                    f"{declared[i]} entries but lists {widths[i] - 1} (truncated or malformed)"
                )


def _check_ply_result(label: str, header: _PlyHeader, geom: trimesh.Trimesh, vertices: NDArray,
                      uv: NDArray | None) -> NDArray | None:
    """Counts of what trimesh read against the header; the exact per-vertex UVs."""
    raw = geom.metadata.get("_ply_raw", {})
    nv = header.count("vertex")
    if not header.face_texcoord and len(vertices) != nv:
        raise MeshError(f"{label}: the header declares {nv} vertices, trimesh read {len(vertices)}")
    face = raw.get("face", {}).get("data")
    if face is not None:
        if isinstance(face, dict):
            lists = next((face[k] for k in ("vertex_indices", "vertex_index") if k in face), None)
        else:
            names = face.dtype.names or ()
            key = next((k for k in ("vertex_indices", "vertex_index") if k in names), None)
            lists = None if key is None else face[key]["f1"] if face[key].dtype.names else face[key]
        if lists is not None:
            nf = header.count("face")
            if len(lists) != nf:
                raise MeshError(f"{label}: the header declares {nf} faces, trimesh read {len(lists)}")
            sizes = np.array([len(f) for f in lists]) if lists.dtype == object else np.full(
                len(lists), np.shape(lists)[1] if np.ndim(lists) == 2 else 0)
            short = np.flatnonzero(sizes < 3)
            if len(short):
                raise MeshError(
                    f"{label}: face {int(short[0])} has {sizes[short[0]]} corners; a face needs 3"
                )
    if header.face_texcoord:
        return uv
    vdata = raw.get("vertex", {}).get("data")
    if vdata is None:
        return uv
    fields = vdata.keys() if isinstance(vdata, dict) else (vdata.dtype.names or ())
    for u, v in (("texture_u", "texture_v"), ("u", "v"), ("s", "t")):
        if u in fields and v in fields:
            return np.column_stack(
                [np.asarray(vdata[u], dtype=np.float64).reshape(-1),
                 np.asarray(vdata[v], dtype=np.float64).reshape(-1)]
            )
    return uv


_PLY_SIZES = {
    "char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
    "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
    "double": 8, "float64": 8,
}


def _diagnose_binary_ply(label: str, data: bytes, header: _PlyHeader) -> None:
    """Say how a binary PLY that trimesh refused differs from its header (vertex, then faces)."""
    body = len(data) - header.size
    offset = 0
    for _name, count, props in header.elements:
        scalar = [_PLY_SIZES.get(t) for _, t in props if not t.startswith("list")]
        lists = [t.split() for _, t in props if t.startswith("list")]
        if None in scalar or any(len(t) != 3 or t[1] not in _PLY_SIZES or t[2] not in _PLY_SIZES
                                 for t in lists):
            return
        stride = sum(scalar) + sum(_PLY_SIZES[t[1]] + 3 * _PLY_SIZES[t[2]] for t in lists)
        need = offset + count * stride  # lists counted as triangles: the least they can hold
        if body < need:
            raise MeshError(
                f"{label}: the binary PLY is truncated: its header declares {_describe(header)}, "
                f"which needs at least {need} bytes of data, the file has {body}"
            )
        if lists:
            return  # list sizes vary from here on; trimesh's message below covers the rest
        offset = need
    if body > offset:
        raise MeshError(
            f"{label}: the binary PLY has {body - offset} bytes more than its header declares "
            f"({_describe(header)})"
        )


def _describe(header: _PlyHeader) -> str:
    plural = {"vertex": "vertices", "face": "faces", "edge": "edges"}
    return ", ".join(f"{count} {plural.get(name, name)}" for name, count, _ in header.elements)


def _explain_trimesh_error(suffix: str, exc: Exception) -> str:
    message = str(exc).strip() or type(exc).__name__
    if suffix == ".ply" and "unexpected length" in message:
        return (
            "the binary PLY face data does not match its header: the file is truncated or has "
            "extra bytes, or its faces mix polygon sizes (trimesh reads binary PLY faces of one "
            "size only)"
        )
    if "could not be read to its end" in message:
        return f"a value in the file is not a number (trimesh: {message})"
    return f"trimesh could not read it as {suffix[1:].upper()} ({type(exc).__name__}: {message})"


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
    file is removed if anything fails. OBJ readers drop vertices no face uses, so a mesh with such
    vertices reloads from OBJ with fewer vertices (PLY keeps them).
    """
    target = Path(path)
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
    if suffix == ".obj":
        def write(fh: IO[bytes]) -> None:
            _write_obj(fh, mesh, verts, normals)
    else:
        binary = encoding != "ascii"

        def write(fh: IO[bytes]) -> None:
            _write_ply(fh, mesh, verts, normals, binary=binary)
    try:
        _write_atomic(target, write)
    except OSError as exc:
        raise MeshError(f"{label}: cannot write: {exc.strerror or exc}") from None
    return target


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _write_atomic(target: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write through a temporary file in target's directory, then os.replace it over target."""
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
    try:
        with open(tmp, "xb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _rows(prefix: str, values: NDArray) -> str:
    """Text lines 'prefix a b c' with the shortest decimals that read back to the same float64 (one
    %-format over the whole array, no Python loop over rows)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return ""
    line = prefix + " ".join(["%r"] * values.shape[1]) + "\n"
    return (line * len(values)) % tuple(values.ravel().tolist())


def _obj_face_lines(mesh: Mesh) -> str:
    """The 'f' lines, the same for every frame of a mesh: made once and kept on it."""
    cached = getattr(mesh, "_proxygrid_obj_faces", None)
    if cached is None:
        f = (mesh.faces + 1).astype(np.int64)
        if mesh.uv is not None:
            line, cols = "f %d/%d/%d %d/%d/%d %d/%d/%d\n", np.repeat(f, 3, axis=1)
        else:
            line, cols = "f %d//%d %d//%d %d//%d\n", np.repeat(f, 2, axis=1)
        cached = (line * len(f)) % tuple(cols.ravel().tolist()) if len(f) else ""
        object.__setattr__(mesh, "_proxygrid_obj_faces", cached)
    return cached


def _write_obj(fh: IO[bytes], mesh: Mesh, vertices: NDArray, normals: NDArray) -> None:
    """OBJ with one v, vt (if UVs) and vn line per vertex, so corner indices are all equal and
    the reader keeps the vertex order."""
    out = [f"# proxygrid: {len(vertices)} vertices, {len(mesh.faces)} triangles\n",
           f"o {mesh.name}\n", _rows("v ", vertices)]
    if mesh.uv is not None:
        out.append(_rows("vt ", mesh.uv))
    out.append(_rows("vn ", normals))
    out.append(_obj_face_lines(mesh))
    fh.write("".join(out).encode("utf-8"))


def _write_ply(fh: IO[bytes], mesh: Mesh, vertices: NDArray, normals: NDArray, *,
               binary: bool) -> None:
    """PLY with double x y z nx ny nz (s t) per vertex and uchar/int triangle lists."""
    columns = [vertices, normals] + ([mesh.uv] if mesh.uv is not None else [])
    names = ["x", "y", "z", "nx", "ny", "nz"] + (["s", "t"] if mesh.uv is not None else [])
    table = np.column_stack(columns).astype(np.float64)
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        f"comment proxygrid: {mesh.name}",
        f"element vertex {len(table)}",
        *[f"property double {name}" for name in names],
        f"element face {len(mesh.faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    fh.write(("\n".join(header) + "\n").encode("ascii"))
    if binary:
        fh.write(table.astype("<f8").tobytes())
        face_table = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
        face_table["n"] = 3
        face_table["i"] = mesh.faces
        fh.write(face_table.tobytes())
    else:
        fh.write(_rows("", table).encode("ascii"))
        fh.write("".join(f"3 {a} {b} {c}\n" for a, b, c in mesh.faces.tolist()).encode("ascii"))
