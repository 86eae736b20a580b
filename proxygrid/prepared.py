"""The per-mesh preparation (welded arrays, KD-tree, incidence), made once and kept on the mesh."""

from __future__ import annotations

from .region import PreparedMesh


def prepared(mesh) -> PreparedMesh:
    """The PreparedMesh of a loaded Mesh, built on first use and cached on it."""
    prep = getattr(mesh, "_proxygrid_prepared", None)
    if prep is None:
        prep = PreparedMesh.build(mesh.welded_vertices, mesh.welded_faces, tree=mesh.kdtree)
        object.__setattr__(mesh, "_proxygrid_prepared", prep)
    return prep
