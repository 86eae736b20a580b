"""Flat lattice sheets for the tests: arrays, or an OBJ file."""

import numpy as np


def sheet(n=31, half=1.0):
    """A flat n x n lattice sheet in z = 0 on [-half, half]^2, each cell split in two triangles."""
    x, y = np.meshgrid(np.linspace(-half, half, n), np.linspace(-half, half, n), indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return v, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def write_sheet(path, n=9):
    """A flat n x n lattice sheet in z = 0 on [-1, 1]^2, as OBJ."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    idx = np.arange(n * n).reshape(n, n) + 1
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    lines = [f"v {p} {q} 0.0" for p, q in zip(x.ravel(), y.ravel(), strict=True)]
    lines += [f"f {i} {j} {k}" for i, j, k in zip(a, b, c, strict=True)]
    lines += [f"f {i} {j} {k}" for i, j, k in zip(a, c, d, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path
