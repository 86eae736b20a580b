"""Generate data/sheet.obj, the demo mesh: a slightly wavy square sheet with UVs.

The sheet spans [-1, 1] x [-1, 1] in x and y; its height is z = 0.08 sin(pi x) sin(pi y), four
gentle bumps that are exactly flat along the axes (so a force sliding along y = 0 stays on the
surface). A 71 x 71 vertex lattice, each square split along alternating diagonals: 5,041 vertices and
9,800 triangles. UVs are (x + 1) / 2, (y + 1) / 2. Coordinates are rounded to 7 decimals, so the file
is the same on every machine.

    python data/make_demo.py                 # writes data/sheet.obj
    python data/make_demo.py --out FILE.obj
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

#: Vertices per side.
N = 71
#: Height of the bumps.
AMPLITUDE = 0.08
DIGITS = 7
HERE = Path(__file__).resolve().parent


def sheet(n: int = N, amplitude: float = AMPLITUDE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (n*n, 3), UVs (n*n, 2) and faces (2 (n-1)^2, 3) of the demo sheet."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    z = amplitude * np.sin(np.pi * x) * np.sin(np.pi * y)
    vertices = np.round(np.column_stack([x.ravel(), y.ravel(), z.ravel()]), DIGITS) + 0.0  # no -0.0
    uv = np.round((vertices[:, :2] + 1.0) / 2.0, DIGITS) + 0.0
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    flip = ((np.arange(n - 1)[:, None] + np.arange(n - 1)[None, :]) % 2).astype(bool)
    # alternate the diagonal, so the triangulation has no preferred direction
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1)).reshape(-1, 3)
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1)).reshape(-1, 3)
    faces = np.concatenate([t1, t2])
    return vertices, uv, faces


def obj_text(vertices: np.ndarray, uv: np.ndarray, faces: np.ndarray, name: str = "sheet") -> str:
    """An OBJ with one v and vt line per vertex (shortest round-trip decimals) and f a/a b/b c/c."""
    lines = [f"# proxygrid demo sheet, made by data/make_demo.py: {len(vertices)} vertices, {len(faces)} triangles",
             f"o {name}"]
    lines += ["v " + " ".join(map(repr, row)) for row in vertices.tolist()]
    lines += ["vt " + " ".join(map(repr, row)) for row in uv.tolist()]
    lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in (faces + 1).tolist()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "sheet.obj", help="output file (default data/sheet.obj)")
    args = parser.parse_args(argv)
    args.out.write_text(obj_text(*sheet()), encoding="utf-8", newline="\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
