"""What the OBJ and PLY readers and writers share: the arrays a reader hands to `Mesh`, the tokens of a
text, numbers parsed from byte ranges in one pass, corners split into vertices, polygons and triangle
strips cut into triangles, and exact decimal text.

Nothing here loops in Python over vertices, faces or tokens: tokens and byte ranges are index arrays
into the file's bytes, and one ``np.fromstring`` reads all the numbers of a kind at once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

#: The bytes that separate tokens: space, tab, newline, vertical tab, form feed, carriage return.
_SPACE = np.zeros(256, dtype=bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True


class MeshArrays(NamedTuple):
    """A mesh as a file reader hands it over (checked: finite, faces in range).

    vertices (n, 3) float64, faces (m, 3) int64 triangles, uv (n, 2) or None, normals (n, 3) or None,
    layout: the file's own numbering (`proxygrid.io.layout.FileLayout`), or None.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    uv: NDArray[np.float64] | None
    normals: NDArray[np.float64] | None
    layout: object | None = None


class Tokens(NamedTuple):
    """The whitespace-separated tokens of a text: byte ranges [start, end) into ``buf``."""

    buf: NDArray[np.uint8]
    start: NDArray[np.int64]
    end: NDArray[np.int64]
    line: NDArray[np.int64]  # 0-based line of each token
    newlines: NDArray[np.int64]  # byte offset of every newline

    def text(self, i: int) -> str:
        """Token i as text."""
        return self.buf[self.start[i] : self.end[i]].tobytes().decode("utf-8", errors="replace")

    def line_text(self, line: int) -> str:
        """Line `line` (0-based) without its newline and surrounding whitespace."""
        first = 0 if line == 0 else int(self.newlines[line - 1]) + 1
        last = int(self.newlines[line]) if line < len(self.newlines) else len(self.buf)
        return self.buf[first:last].tobytes().decode("utf-8", errors="replace").strip()


def tokenize(data: bytes) -> Tokens:
    """The tokens of `data` and the line each is on."""
    buf = np.frombuffer(data, dtype=np.uint8)
    word = ~_SPACE[buf]
    edge = np.zeros(len(buf) + 1, dtype=bool)  # where a token starts or ends: they alternate
    edge[0] = len(buf) > 0 and word[0]
    np.not_equal(word[1:], word[:-1], out=edge[1:-1])
    edge[-1] = len(buf) > 0 and word[-1]
    edges = np.flatnonzero(edge)
    start, end = edges[0::2], edges[1::2]
    newlines = np.flatnonzero(buf == 10)
    return Tokens(buf, start, end, np.searchsorted(newlines, start), newlines)


class NotANumber(Exception):
    """Range `index` of those asked for is not a number of the type asked for (a signal from
    `numbers` to the reader, which words the error; never seen by users)."""

    def __init__(self, index: int) -> None:
        super().__init__(index)
        self.index = index


def numbers(buf: NDArray[np.uint8], start: NDArray, end: NDArray, dtype: type = np.float64) -> NDArray:
    """The numbers written in the byte ranges [start, end) of `buf`, in one pass of np.fromstring.

    The ranges must be non-empty, increasing and apart (a byte between any two). Raises NotANumber
    with the first range that does not hold one number of `dtype`.
    """
    if len(start) == 0:
        return np.empty(0, dtype=dtype)
    flip = np.zeros(len(buf) + 1, dtype=bool)  # inside a range from its start to its end
    flip[start] = True
    flip[end] = True
    text = np.where(np.logical_xor.accumulate(flip[:-1]), buf, np.uint8(32)).tobytes()
    values = _read(text, dtype)
    if values is not None and len(values) == len(start):
        return values
    lo, hi = 0, len(start) - 1  # the first range whose prefix does not read: bisect
    while lo < hi:
        mid = (lo + hi) // 2
        prefix = _read(text[: end[mid]], dtype)
        if prefix is not None and len(prefix) == mid + 1:
            lo = mid + 1
        else:
            hi = mid
    raise NotANumber(lo)


def _read(text: bytes, dtype: type) -> NDArray | None:
    try:
        return np.fromstring(text, dtype=dtype, sep=" ")
    except ValueError:
        return None


def split_corners(*columns: NDArray[np.int64]) -> tuple[NDArray[np.int64], list[NDArray[np.int64]]]:
    """One vertex per distinct combination of the corners' indices (position, UV, normal).

    Parameters
    ----------
    *columns : (c,) int
        Per corner: its position index, then any other indices it carries.

    Returns
    -------
    corner_vertex : (c,) int64
        The new vertex of each corner.
    picks : list of (p,) int64
        For each column, the index each new vertex takes from it.

    Notes
    -----
    The new vertices are numbered as trimesh's ``unmerge_faces`` numbers them, so that loading stays
    what it was: the distinct combinations sorted by their last column first, then ordered by position
    index with numpy's default (not stable) argsort. With only the position column, this keeps the
    used positions in their order and drops the unused ones.
    """
    stack = np.column_stack(columns).astype(np.int64)
    if stack.shape[1] == 1:
        combos, inverse = np.unique(stack[:, 0], return_inverse=True)
        combos = combos[:, None]
    else:
        combos, inverse = np.unique(stack[:, ::-1], axis=0, return_inverse=True)
        combos = combos[:, ::-1]
    order = combos[:, 0].argsort()
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rank[inverse.reshape(-1)], [np.ascontiguousarray(col) for col in combos[order].T]


def triangulate(corners: NDArray[np.int64], sizes: NDArray[np.int64], *, by_kind: bool) -> NDArray[np.int64]:
    """Triangles of polygons given as their corners in a row: (m,) sizes, sum(sizes) corners.

    A quad (a, b, c, d) makes (a, b, c), (c, d, a); a larger polygon the fan (a, i, i + 1) from its
    first corner. ``by_kind`` orders them as trimesh's ``triangulate_quads``: the triangles, then every
    quad's first half, then every quad's second half, then the fans; otherwise polygon by polygon.
    Polygons with fewer than 3 corners make none.
    """
    sizes = np.asarray(sizes, dtype=np.int64)
    if len(sizes) and len(corners) == 3 * len(sizes) and bool((sizes == 3).all()):
        return np.array(corners, dtype=np.int64).reshape(-1, 3)  # triangles only: they are the corners
    count = np.maximum(sizes - 2, 0)
    polygon = np.repeat(np.arange(len(sizes)), count)
    j = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    quad = sizes[polygon] == 4
    local = np.column_stack([np.zeros_like(j), j + 1, j + 2])
    local[quad & (j == 1)] = [2, 3, 0]
    first = np.cumsum(sizes) - sizes
    triangles = corners[first[polygon][:, None] + local]
    if by_kind:
        kind = np.where(sizes[polygon] == 3, 0, np.where(quad, 1 + j, 3))
        triangles = triangles[np.argsort(kind, kind="stable")]
    return triangles.astype(np.int64)


def strip_triangles(indices: NDArray[np.int64], counts: NDArray[np.int64]) -> NDArray[np.int64]:
    """Triangles of triangle strips: rows of `counts` indices one after another, where -1 (and each
    row's end) restarts a strip.

    Triangle k of a strip s is (s[k], s[k + 1], s[k + 2]) for even k and (s[k + 1], s[k], s[k + 2])
    for odd k, so that all keep the strip's orientation. Strips shorter than 3 make none; degenerate
    triangles (a repeated index, the glue between strips) are dropped.
    """
    indices = np.asarray(indices, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    row = np.repeat(np.arange(len(counts)), counts)
    s = np.full(len(indices) + len(counts), -1, dtype=np.int64)  # a -1 after every row
    s[np.arange(len(indices)) + row] = indices
    stop = np.flatnonzero(s == -1)
    start = np.zeros_like(stop)
    start[1:] = stop[:-1] + 1
    count = np.maximum(stop - start - 2, 0)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    at = np.repeat(start, count) + k
    odd = k % 2
    triangles = np.column_stack([s[at + odd], s[at + 1 - odd], s[at + 2]])
    a, b, c = triangles.T
    return triangles[(a != b) & (b != c) & (a != c)]


def text_rows(prefix: str, values: NDArray, number: str = "%r") -> str:
    """Lines 'prefix a b c' of an (r, k) array in one %-format (no Python loop over rows).

    ``"%r"`` writes floats as the shortest decimal that reads back to the same float64.
    """
    values = np.asarray(values)
    if values.size == 0:
        return ""
    line = prefix + " ".join([number] * values.shape[1]) + "\n"
    return (line * len(values)) % tuple(values.ravel().tolist())
