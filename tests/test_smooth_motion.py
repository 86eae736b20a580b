"""Smoothness in time (issue 8): a force gliding over a curved surface at constant speed.

A sphere of radius five deformation radii, a force sliding along a great circle, pressing along the
inward normal. Once the motion has settled, the peak of the solved surface (the proxy grid's largest
node displacement) changes less than 0.5 % from frame to frame with the true-edge clamping, where
the staircase rule of DESIGN.md varies visibly. The peak over the mesh's vertices is printed too (it
also samples the field at the vertices, so it moves with the mesh's resolution).
"""

import numpy as np
import trimesh

import proxygrid as pg
from proxygrid.pipeline import grid as proxy_mod

R = 0.2
FRAMES = 40
SETTLED = 15  # frames left out while the motion builds up


def glide(monkeypatch, curved: bool):
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=5 * R)
    mesh = pg.load_mesh((sphere.vertices, sphere.faces))
    angles = np.linspace(0.0, 0.8, FRAMES)  # constant speed: 0.02 radians (0.1 R) per frame
    centers = {k + 1: [5 * R * np.sin(a), 0.0, 5 * R * np.cos(a)] for k, a in enumerate(angles)}
    inward = {k + 1: [-np.sin(a), 0.0, -np.cos(a)] for k, a in enumerate(angles)}
    force = pg.Force(centers, inward, 1.0, R, R)
    if not curved:
        monkeypatch.setattr(proxy_mod.ProxyGrid, "edge_for", lambda self, slopes: None)
    scene = pg.Scene(mesh, pg.Material(density=1e-3, damping=1.0), [force], resolution=33)
    frames = list(scene.frames(1, FRAMES))[SETTLED:]
    monkeypatch.undo()
    grid_peak = np.array([max(np.linalg.norm(q, axis=2).max() for q in f.stats["grid_displacement"]) for f in frames])
    vertex_peak = np.array([np.linalg.norm(f.displacement, axis=1).max() for f in frames])
    change = [np.abs(np.diff(p)).max() / p.mean() for p in (grid_peak, vertex_peak)]
    return change


def test_peak_is_smooth_in_time_with_the_true_edge(monkeypatch):
    stair = glide(monkeypatch, curved=False)
    true = glide(monkeypatch, curved=True)
    print(f"\nlargest frame-to-frame change of the peak: staircase {stair[0]:.3%} (at the vertices {stair[1]:.3%}), "
          f"true edge {true[0]:.3%} (at the vertices {true[1]:.3%})")
    assert true[0] < 0.005
    assert stair[0] > 2 * true[0]
