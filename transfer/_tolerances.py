"""Every tolerance the transfer package uses, named once.

All are dimensionless: each is scaled by a length of the input where it is used.
"""

#: Grid.contains / barycentric_matrix: a point may lie this far outside the grid's closed
#: rectangle, relative to the grid's scale (the larger of its extent and its largest corner
#: coordinate), and still count as inside (it is then clamped onto the rectangle).
GRID_RTOL = 1e-12

#: locate_points: a point lies in a triangle when its smallest barycentric coordinate is
#: >= -BARY_TOL (a distance of about BARY_TOL times the triangle's height outside an edge).
BARY_TOL = 1e-10

#: locate_points: a triangle whose doubled signed area is at most DEGENERATE_RTOL times its
#: longest edge squared (height below DEGENERATE_RTOL * longest edge) is degenerate and skipped.
#: Smaller than BARY_TOL, so the neighbours' tolerance covers the sliver a skipped face leaves.
DEGENERATE_RTOL = 1e-14

#: barycentric_matrix: a point whose cell coordinate (u - origin) / h is within NODE_SNAP_RTOL
#: times the grid's scale (in units of h) of an integer is snapped onto that node line, so points
#: computed as node coordinates get weight exactly 1 on their node (a few ulps of round-off).
NODE_SNAP_RTOL = 4e-16
