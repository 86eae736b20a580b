"""The proxy-grid pipeline on real meshes (../shared/meshes): locality, no cracks, seams, no flips."""

from pathlib import Path

import numpy as np
import pytest

from proxygrid import Force, deform, load_mesh
from proxygrid.deform import DeformReport

from _reported import warned_as_reported

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"
# All four meshes; the teapot's regions include tubes cut across their open rims (annuli whose
# inner loops the map may shrink below a grid cell: held by the nearest node, proxygrid.pipeline.grid).
NAMES = ["stanford-bunny", "spot", "suzanne", "teapot"]
POSITIONS = 20
#: The staircase edge of DESIGN.md's active-node rule leaves an O(h^2) step where the region ends;
#: at 33 nodes a fine mesh can see it as a crack at a few positions, at 65 none here.
RESOLUTION = 65


@pytest.fixture(scope="module", params=NAMES)
def mesh(request):
    return load_mesh(MESHES / f"{request.param}.obj")


def edges_of(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def random_forces(mesh, seed, count=POSITIONS, scale=0.06):
    rng = np.random.default_rng(seed)
    V = mesh.welded_vertices
    diag = np.linalg.norm(V.max(0) - V.min(0))
    picks = rng.choice(len(V), size=count, replace=False)
    for p in picks:
        radius = scale * diag * rng.uniform(0.7, 1.3)
        normal_ish = rng.normal(size=3)
        yield Force(V[p] + rng.normal(scale=0.01 * diag, size=3), normal_ish, 1.0, radius / 3, radius)


def test_locality_cracks_seams_and_flips(mesh):
    W = mesh.welded_vertices
    edges = edges_of(mesh.welded_faces)
    deformed_any = 0
    for force in random_forces(mesh, seed=7):
        s = force.at(1)
        report = DeformReport()
        with warned_as_reported(report):
            out = deform(mesh, [force], resolution=RESOLUTION, report=report)
        d_loaded = out - mesh.vertices
        # every copy of a seam vertex moves identically
        dw = np.zeros_like(W)
        dw[mesh.weld_index] = d_loaded
        assert np.array_equal(d_loaded, dw[mesh.weld_index])
        mag = np.linalg.norm(dw, axis=1)
        peak = mag.max()
        if peak == 0:
            continue
        deformed_any += 1
        # locality: nothing farther than the deformation radius moves
        moved = mag > 0
        assert np.all(np.linalg.norm(W[moved] - s.center, axis=1) < s.deform_radius)
        # no cracks: the strain across the region's edge stays below the largest inside it
        strain = np.linalg.norm(dw[edges[:, 0]] - dw[edges[:, 1]], axis=1) / np.linalg.norm(
            W[edges[:, 0]] - W[edges[:, 1]], axis=1
        )
        # (a closed piece wholly inside the sphere is left unmoved by design and reported)
        held = np.zeros(len(W), bool)
        for ids in report.unmoved:
            held[ids] = True
        crossing = (moved[edges[:, 0]] != moved[edges[:, 1]]) & ~held[edges].any(axis=1)
        inner = moved[edges[:, 0]] & moved[edges[:, 1]]
        if crossing.any():
            assert strain[crossing].max() < strain[inner].max()
        # scaled so the peak is a fifth of the deformation radius: no triangle flips
        scaled = W + dw * (0.2 * s.deform_radius / peak)
        f = mesh.welded_faces
        n0 = np.cross(W[f[:, 1]] - W[f[:, 0]], W[f[:, 2]] - W[f[:, 0]])
        n1 = np.cross(scaled[f[:, 1]] - scaled[f[:, 0]], scaled[f[:, 2]] - scaled[f[:, 0]])
        touched = moved[f].any(axis=1)
        assert np.all(np.einsum("ij,ij->i", n0[touched], n1[touched]) > 0)
    assert deformed_any >= POSITIONS * 3 // 4, f"only {deformed_any} of {POSITIONS} forces deformed the mesh"


def test_readme_example_number():
    """The README's Python example pushes spot in by about 0.0025 (mesh units): 0.0024191 (0.0024852 while the
    load's edge counted whole nodes)."""
    mesh = load_mesh(MESHES / "spot.obj")
    force = Force(center=[0.0, 0.2, 0.6], direction=[0, 0, -1], magnitude=50.0, force_radius=0.1, deform_radius=0.3)
    from proxygrid import Material

    vertices = deform(mesh, [force], Material(b=1.0, c=2.0, d=1.0))
    assert abs(np.abs(vertices - mesh.vertices).max() / 0.0024191 - 1) < 0.02
