"""Small assets as an artist's file would have them: quads, UV seams, an unused vertex (made here)."""

from pathlib import Path

import numpy as np

#: Quads per side of the sheet, and the column of vertices where its UVs are cut (a seam).
QUADS, SEAM = 10, 5


def quad_sheet_arrays(n: int = QUADS):
    """A flat 2 x 2 sheet of n x n quads, vertices on a (n+1)^2 lattice, z = 0; and its quads (n*n, 4)."""
    s = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(s, s, indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    quads = np.column_stack([a, a + n + 1, a + n + 2, a + 1])
    return v, quads


def write_quad_obj(path: Path, n: int = QUADS) -> Path:
    """The sheet as OBJ: quads (one corner of the last face made a triangle plus a pentagon-free mix:
    the first row of faces split into two triangles each), UVs cut along column SEAM (two ``vt`` per
    vertex there), one ``vt`` per other vertex, an unused ``v`` line in the middle of the list, a
    comment, a group and a material line that must come back as written."""
    v, quads = quad_sheet_arrays(n)
    nv = len(v)
    unused = nv // 2  # the unused v line goes here: indices at or after it shift by one
    shift = lambda k: k + (k >= unused)  # noqa: E731
    lines = ["# an artist's sheet", "mtllib sheet.mtl", "o sheet"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in v[:unused].tolist()] + ["v 5.0 5.0 5.0"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in v[unused:].tolist()]
    uv = (v[:, :2] + 1) / 2
    lines += [f"vt {a!r} {b!r}" for a, b in uv.tolist()]
    seam_vertices = np.flatnonzero(np.isclose(v[:, 0], np.linspace(-1, 1, n + 1)[SEAM]))
    second = {int(k): nv + i for i, k in enumerate(seam_vertices)}  # the seam's second vt, right side
    lines += [f"vt {float(uv[k, 0]) + 0.5!r} {float(uv[k, 1])!r}" for k in seam_vertices]
    lines += ["g sheet", "usemtl skin"]
    for f, quad in enumerate(quads):
        right = f // n >= SEAM  # faces right of the seam take the second vt of seam vertices
        vts = [second[int(k)] if right and int(k) in second else int(k) for k in quad]
        corners = [f"{shift(int(k)) + 1}/{t + 1}" for k, t in zip(quad, vts, strict=True)]
        if f % n == 0:  # the first face of each column: two triangles
            lines.append("f " + " ".join(corners[:3]))
            lines.append("f " + " ".join([corners[2], corners[3], corners[0]]))
        else:
            lines.append("f " + " ".join(corners))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_quad_ply(path: Path, n: int = QUADS) -> Path:
    """The sheet as ASCII PLY with quads, per-vertex s t, and an unused vertex at the end."""
    v, quads = quad_sheet_arrays(n)
    v = np.vstack([v, [[5.0, 5.0, 5.0]]])
    uv = (v[:, :2] + 1) / 2
    header = ["ply", "format ascii 1.0", f"element vertex {len(v)}", "property double x", "property double y",
              "property double z", "property double s", "property double t", f"element face {len(quads)}",
              "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(repr(float(x)) for x in (*p, *t)) for p, t in zip(v, uv, strict=True)]
    faces = ["4 " + " ".join(str(int(k)) for k in q) for q in quads]
    path.write_text("\n".join(header + rows + faces) + "\n")
    return path


def lines_of(path: Path, keyword: str) -> list[str]:
    """The lines of an OBJ file that start with `keyword` and a space."""
    return [ln for ln in Path(path).read_text().splitlines() if ln.split(" ", 1)[0] == keyword]
