"""Meshes in and out: `load_mesh` (from an OBJ or PLY file, a trimesh or pyvista object or a
(vertices, faces) pair) and `save_mesh` (a deformed copy, written exactly and atomically, in the
input file's own numbering: `proxygrid.io.layout`). The formats' readers and writers are `proxygrid.io.obj`
and `proxygrid.io.ply`. Importing this module imports numpy and scipy only: trimesh is imported when a
trimesh object is passed in, pyvista only when a pyvista object is.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import atomic as _atomic, obj, ply
from .._errors import MeshError
from .mesh import Mesh

if TYPE_CHECKING:
    import trimesh

__all__ = ["MESH_SUFFIXES", "MeshLike", "load_mesh", "save_mesh"]

#: File types read and written (by `proxygrid.io.obj` and `proxygrid.io.ply`).
MESH_SUFFIXES = (".obj", ".ply")

MeshLike = Any  # str | os.PathLike | Mesh | trimesh.Trimesh | pyvista.PolyData | (vertices, faces)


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
    """A Mesh from an OBJ or PLY file, read by `proxygrid.io.obj` or `proxygrid.io.ply`."""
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
    mesh read from a file is written in that file's own numbering (`proxygrid.io.layout`): an OBJ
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

