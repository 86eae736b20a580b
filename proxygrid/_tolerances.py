"""Every tolerance and small numerical constant proxygrid uses, in one place (as transfer/_tolerances.py).

Each is relative unless its comment says otherwise. Change one here and it changes everywhere.
"""

# --------------------------------------------------------------------------- mesh and I/O
WELD_TOLERANCE = 1e-12
"""Vertices closer than this times the bounding-box diagonal are welded into one."""
NORMAL_MATCH_TOLERANCE = 1e-6
"""Two copies of a welded vertex whose input normals agree to this (per component) share one
recomputed normal on save; copies whose normals differ more (a hard edge) keep their own."""

# --------------------------------------------------------------------------- grid (step 4)
MIN_ACTIVE_NODES = 13
"""A piece whose grid has fewer active nodes than the 13-point stencil's own footprint is too small to
solve alone (left unmoved and said), where the grid is fine enough that the force's whole disc would
hold that many (pi R^2 / h^2 >= MIN_ACTIVE_NODES); on a coarser grid every piece is as coarse, and is
solved."""

# --------------------------------------------------------------------------- followers (step 1)
SITS_ON = 0.25
"""A piece that is not solved alone follows the solved surface when its nearest vertex inside the
region lies within SITS_ON times the deformation radius (plus SITS_ON_EDGES of its median edge
length) of it; farther, it stays still and is said."""
SITS_ON_EDGES = 2.0
"""See SITS_ON: the part of the reach counted in the piece's own edge lengths, so a coarse piece
whose vertices sit a few edges from the surface it belongs to still follows."""
LAYER_GAP = 0.03
"""A piece is a layer on a larger solved one (a strap on a body, one of two overlapping sheets) when
at least LAYER_SHARE of its vertices inside the region lie within LAYER_GAP times the deformation
radius of it: it follows rather than denting on its own."""
LAYER_SHARE = 0.5
"""See LAYER_GAP."""
FOLD_PARTS_MAX = 8
"""A patch that folds under every map is split where its faces turn over when that gives 2 to this
many parts (solved or followed each); more parts is not a fold but a crumpled patch, left to follow."""
FADE_BAND = 0.2
"""A follower's motion fades smoothly to zero over the outer FADE_BAND of the region's radius."""

# --------------------------------------------------------------------------- select (step 1)
BOX_BALL_MARGIN = 1.05
"""The box region's patch is gathered from the ball around its square, this much wider."""
EXIT_BISECTIONS = 40
"""Bisection steps for where a chord leaves a capsule (2^-40 of the chord)."""

# --------------------------------------------------------------------------- cut
CUT_MIN = 1e-3
"""A cut point is kept at least this fraction of its edge away from the inside corner, so that no
face of the inside part is a sliver of zero area."""
EXIT_ROUNDS = 4
"""Rounds of "leave the shape that holds the point" along an edge, for a union of shapes."""

# --------------------------------------------------------------------------- flatten (step 2)
FLIP_TOL = 1e-10
"""A face is flipped when its signed uv area is <= FLIP_TOL times the mean absolute uv area."""
DEGENERATE_TOL = 1e-12
"""A face is degenerate in 3D when its area is <= DEGENERATE_TOL times the mean face area: the
conformal energy only keeps its points in line, and it never counts as a fold."""
AXIS_TOL = 1e-6
"""u_axis is unusable when its tangent part at the center is shorter than AXIS_TOL times its length."""
NORMAL_TOL = 1e-6
"""The area-weighted mean normal is unusable (a closed or tube-like patch) when the length of the
summed area vectors is <= NORMAL_TOL times the total area; the fitted plane's normal is used."""
RING_REG = 1e-2
"""Boundary-first map: weight, relative to the mean diagonal, that keeps the outer ring's log scale
factors near their per-edge extrapolation while they are fitted to the fluxes of the cut."""
CUT_TOL = 1e-6
"""Boundary-first map: a cut point closer to its inside vertex than this fraction of the edge
counts as this close."""
OUTER_TIE = 1e-3
"""Mean-value embedding: loops whose mean distance from the center is within this relative margin
of the farthest tie for the outer one (the region's edge); the longest of them is taken."""
CLOSEST_CANDIDATES = 8
"""Closest point on a surface of many points at once: the triangles whose centroids are nearest,
this many, are examined (with those around the nearest vertex)."""
CLOSEST_MARGIN = 1e-9
"""Closest point on a patch: faces within this relative margin of the nearest vertex's distance
are examined."""

# --------------------------------------------------------------------------- grid (steps 3 to 5)
INSIDE_SAMPLES = 8
"""Barycentric samples per side of a face that crosses the region's edge, to measure how much of it
lies inside."""
BOX_EDGE_TOL = 1e-9
"""Relative tolerance (of h) for a lattice vertex sitting on the box's edge to count as inside."""
SPHERE_EDGE_TOL = 1e-9
"""A node whose rest position lies within this relative distance of a sphere's surface counts as on
it, so that round-off (which differs between projections) never decides whether it is active."""
GRID_FIT_TOL = 1e-9
"""A grid with spacing h covers the half-width W with ceil(W / h - GRID_FIT_TOL) steps, so that a
half-width that is a whole number of steps up to round-off gets no extra node."""
EDGE_FRACTION_MIN = 1e-12
"""The smallest true-edge fraction handed to the solver (a node on the region's edge)."""
BORDER_BACKOFF = 1e-9
"""A (u,v) step that leaves the patch is lifted this fraction short of its border crossing, so the
point lifted lies on the patch."""
PAIR_MARGIN = 1e-9
"""Segments and border edges are paired when their midpoints are this relatively closer than the
sum of their half lengths (a KD-tree margin for round-off)."""

# --------------------------------------------------------------------------- scenes in time
REST_TOL = 1e-9
"""With no load and no slope, a grid whose displacement and motion over a frame are below this
fraction of the run's peak displacement is put back exactly at rest."""
WAKE_TOL = 1e-7
"""An earlier sphere stays in a moving force's region while it holds a vertex displaced (or moving
over a frame) by more than this fraction of the run's peak; a vertex left outside the region
below it is put back at rest (well under the 1e-6 of the peak that "back at rest" asks for)."""
SETTLE_TOL = 1e-6
"""A held load has settled when the state is within this fraction of the static solution's peak of
that solution (and moves less than that over a frame); it is then set to the static solution."""
SUBSTEP_ROUNDOFF = 1e-12
"""A frame interval over dt that is a whole number up to this relative round-off counts as whole."""

# --------------------------------------------------------------------------- arithmetic guards
TINY = 1e-300
"""A floor for lengths and areas that divide, so a degenerate element gives a finite value."""

# --------------------------------------------------------------------------- render
FRAME_SCALE_FLOOR = 1e-12
"""The framed bounds' diagonal is at least this (absolute), so an empty or one-point mesh frames."""
CAPSULE_LENGTH_TOL = 1e-12
"""A segment force shorter than this times the radius is drawn as a sphere, not a capsule."""
PLACEHOLDER_RADIUS = 1e-9
"""The radius (absolute) of the placeholder sphere an overlay actor is made with before its shape."""
UP_SIGHT_TOL = 1e-9
"""An explicit camera's up vector is along the line of sight when the length of its cross product
with the view vector is <= UP_SIGHT_TOL times the product of their lengths."""

# --------------------------------------------------------------------------- surface metric
METRIC_FLAT_TOL = 1e-9
"""A map whose first fundamental form is within this of the identity at every node is isometric (a
flat piece): the grid keeps the flat stencil, bit for bit."""

# --------------------------------------------------------------------------- moving forces (issue 16)
PAD_MARGIN = 0.5
"""A moving force's padded patch (`proxygrid.pipeline.padded`) reaches this many deformation radii past its
region (and wake) when it is made; it is reused while the region stays inside it."""
PAD_KEEP = 4
"""A scene keeps at most this many padded maps (the least recently used dropped)."""
PAD_SCALE_SPREAD = 1.25
"""A padded map is reused for a region only where its length scale over the region's faces (the
square root of 3D area over (u,v) area; 5th to 95th percentile) varies by at most this factor:
where it varies more (a strongly curved cap, whose wider conformal map shrinks the middle), the
grid's nodes would be spread unevenly over the dent, so the region is flattened itself."""
WAKE_SHAPES = 4
"""A moving force's wake keeps its newest WAKE_SHAPES - 1 regions as they are and merges the older ones
into capsules that hold them (`proxygrid.pipeline.wake`): one along a straight path, so a frame's region test and
grid do not grow with the frames already run (regions that allow segments)."""
WAKE_MERGE_TOL = 1e-4
"""A merged wake capsule is at most this much wider than the widest region it holds (a curved path
gets one capsule per stretch whose sagitta stays within it)."""

# --------------------------------------------------------------------------- flatten solve (issue 16)
ND_MIN = 5000
"""From this many unknowns the flattening's sparse system is factorized in a nested-dissection order
(`proxygrid.pipeline.flatten.ordering`) rather than SuperLU's COLAMD: less fill on a large patch."""
ND_LEAF = 32
"""Nested dissection stops at parts of this many unknowns."""
LSCM_PANEL = 6
"""Columns a panel in SuperLU's factorization of the flattening's system (its default is 20): the
panel workspace is about 32 bytes an unknown a column, 30 of the 165 MB the factorization of 67,523
unknowns peaked at, and 6 factorizes as fast (0.09 s at 17,133 unknowns, 0.52 to 0.58 s at 67,523)."""

COARSE_LATTICE = 2.0
"""The conformal map at the grid's scale (`proxygrid.pipeline.flatten.coarse`): its lattice's spacing, in proxy
grid spacings."""
COARSE_EDGES = 3.0
"""... used where the lattice's spacing is at least this many median edge lengths of the patch (the
mesh at least this much finer than the lattice); on coarser meshes every vertex is solved for."""
COARSE_ENERGY = 1e-3
"""... and kept where its conformal energy per unit of its area is at most this (the full LSCM of a
smooth patch: 1e-6 to 3e-4; the lattice's on caps up to 130 degrees: 5e-6 to 3e-4; on a bunny region
the lattice could not follow, 1.4e-2)."""
COARSE_CONE = 0.05
"""... and tried only where no vertex inside the patch has an angle defect above this (radians): a
cone point, whose map's scale goes like a power of the distance (a smooth dense cap: 3e-5; the
twice-subdivided bunny, whose scan's every original vertex is one: up to 0.2)."""
