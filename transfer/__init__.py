"""transfer: barycentric maps between scattered (u, v) points and a regular grid.

Knows nothing of PDEs or meshes in 3-D; imports only numpy and scipy.

Conventions (the same in every function):

- Points are (n, 2) float64 arrays of (u, v) coordinates. (u, v) are lengths.
- A grid has M x N nodes, i along u on axis 0 and j along v on axis 1, equal spacing h; node
  (i, j) sits at (origin[0] + i*h, origin[1] + j*h). A grid field is an (M, N) or (M, N, k)
  array; node (i, j) has flat index i*N + j (C order), so ``F.reshape(M*N, -1)`` lines up with
  the columns of a barycentric matrix.
- A triangle mesh in (u, v) is vertices_uv (n, 2) float and faces (m, 3) int.
- Interpolation maps are scipy.sparse.csr_matrix, applied with ``@``.
- Bad input raises TransferError (a ValueError) naming the argument, what was expected and what
  was given. Tolerances are named once, in transfer._tolerances.

Public names:

- Grid: the regular grid (origin, h, shape; node_uv(), size, contains()).
- barycentric_matrix(points, grid): W (n, M*N), grid nodes -> points, each cell split in two
  triangles along its (i, j)-(i+1, j+1) diagonal.
- locate_points(points, vertices_uv, faces) -> Location(face, bary, inside).
- locate_nodes(grid, vertices_uv, faces) -> the same Location at every node of a grid (flat order),
  found by binning the triangles over the grid's regular nodes.
- sample_matrix(points, vertices_uv, faces) -> (S (p, n), inside): mesh vertices -> points.
- location_matrix(location, faces, n_vertices) -> S (p, n): the same from a Location already found.
- interpolate(values, location, faces): a vertex field at located points, NaN outside.
"""

from ._errors import TransferError
from .barycentric import barycentric_matrix
from .grid import Grid
from .locate import Location, interpolate, locate_nodes, locate_points, location_matrix, sample_matrix

__all__ = [
    "Grid",
    "Location",
    "TransferError",
    "barycentric_matrix",
    "interpolate",
    "locate_nodes",
    "locate_points",
    "location_matrix",
    "sample_matrix",
]
