"""Resolution independence on a real mesh: the bunny against its one-step midpoint subdivision.

The two meshes are the same piecewise-linear surface, so at 10 seeded force positions the peaks
must agree within 2 % and the fields within 3 % of the peak at the original vertices (issue 3),
at resolution 33 with the default projection. The least-squares conformal map is computed on the
part of each piece inside the sphere, cut exactly at the sphere (proxygrid.pipeline.cut), so its free
border is the same curve on both meshes; a hole of the mesh inside the sphere (the bunny's base)
clamps where the surface ends. Measured (-s), peaks / fields at worst over the 10 positions: force
radius R 0.73 % / 1.6 %, R/2 0.53 % / 1.1 %, R/3 0.81 % / 1.4 %; boundary-first at 129 nodes
1.05 % / 1.4 %. The boundary-first projection, mesh-independent
by construction, is checked at 129 nodes.
"""

import numpy as np
import pytest

from benchmarks.resolution_independence import compare
from proxygrid import ProxygridWarning


def _show(rows, title):
    print(f"\n{title}\n k   peak ratio   field diff / peak")
    for k, (r, d) in enumerate(rows):
        print(f"{k:2d}   {r:10.4f}   {d:10.4f}")


@pytest.mark.parametrize("force_radius", [1.0, 0.5, 1.0 / 3.0])
def test_the_default_map_at_resolution_33(force_radius):
    # at one of the positions a sliver of the bunny inside the sphere holds 10 grid nodes on both meshes
    with pytest.warns(ProxygridWarning, match=r"^forces\[0\]: a piece of \d+ vertices around \(-0.030\d, 0.0386, "
                                              r"-0.015\d\) is too small to solve alone: 10 active grid nodes"):
        rows = np.array(compare(33, force_radius, "conformal"))
    _show(rows, f"resolution 33, force radius {force_radius:.3g} R, conformal")
    assert np.abs(rows[:, 0] - 1).max() < 0.02, rows
    assert rows[:, 1].max() < 0.03, rows


def test_boundary_first_at_resolution_129():
    rows = np.array(compare(129, 1.0 / 3.0, "boundary-first"))
    _show(rows, "resolution 129, force radius R/3, boundary-first")
    assert np.abs(rows[:, 0] - 1).max() < 0.02, rows
    assert rows[:, 1].max() < 0.03, rows
