"""OBJ files: read a triangle mesh from one, write a deformed copy back exactly.

Reading is one vectorized pass over the file's tokens (no Python loop over vertices, faces or tokens):

- ``v x y z`` (numbers after the third, such as colours, are ignored), ``vt u v``, ``vn x y z`` and
  ``f`` lines with corners ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``; indices count from 1, negative
  ones back from the latest line of their kind; a backslash at the end of a line continues it.
  ``usemtl`` groups faces; everything else (comments, ``o``, ``g``, ``s``, ``mtllib``) is skipped.
- The vertices are those trimesh (``process=False``) gives, so that loading stays what it was: one per
  distinct (v, vt, vn) combination that corners use (a UV seam or a hard edge splits a position),
  numbered by `split_corners`; positions that no face uses are dropped; each ``usemtl`` group is split
  on its own, the last group first. UVs only if every corner has one and every ``vt`` line has two
  numbers, normals only if every corner has one.
- A quad becomes (a, b, c), (c, d, a), a larger polygon a fan from its first corner, face by face;
  in a group whose faces all have the same form, by kind (`triangulate`), as trimesh does.
- Bad input is one MeshError naming the file, the line and the problem.

Writing puts one ``v``, ``vt`` (with UVs) and ``vn`` line per vertex in the mesh's order, so all three
indices of a corner are equal and a reader keeps the order; coordinates are the shortest decimals
that read back to the same float64.
"""

from __future__ import annotations

from typing import IO, TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._errors import MeshError
from ._meshfile import MeshArrays, NotANumber, Tokens, numbers, split_corners, text_rows, tokenize, triangulate
from .layout import FileLayout, layout_of

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = ["read_obj", "write_obj"]

_V, _VT, _VN, _F, _USEMTL = 1, 2, 3, 4, 5
_KEYWORDS = {_V: b"v", _VT: b"vt", _VN: b"vn", _F: b"f", _USEMTL: b"usemtl"}
_LEAST = np.array([0, 3, 1, 3, 0, 0])  # numbers a v, vt, vn line must have
_MOST = np.array([0, 3, 2, 3, 0, 0])  # numbers read from it
_WHAT = {_V: ("vertex", "vertices"), _VT: ("texture coordinate", "texture coordinates"),
         _VN: ("normal", "normals")}


class _Lines(NamedTuple):
    """The non-blank lines of the text."""

    kind: NDArray[np.int64]  # keyword code (0: none of ours)
    line: NDArray[np.int64]  # 0-based line number
    first: NDArray[np.int64]  # index of its first token
    count: NDArray[np.int64]  # its tokens, keyword included
    of_token: NDArray[np.int64]  # for each token, the line it is on (index into these arrays)


class _Corners(NamedTuple):
    """The face corners, 0-based indices of their position, UV and normal (-1: none given)."""

    v: NDArray[np.int64]
    vt: NDArray[np.int64]
    vn: NDArray[np.int64]
    sizes: NDArray[np.int64]  # corners per face
    form: NDArray[np.int64]  # indices written per face (how trimesh tells uniform faces)
    line: NDArray[np.int64]  # 0-based line of each face


def read_obj(label: str, data: bytes) -> MeshArrays:
    """The mesh in the OBJ text `data` (the file's bytes); `label` names the file in messages.

    Returns
    -------
    MeshArrays
        Vertices, triangles, and UVs and normals where every corner has one (else None).

    Raises
    ------
    MeshError
        A short, non-numeric or non-finite ``v``/``vt``/``vn`` line, no vertices and faces, a face with
        fewer than 3 corners, a malformed corner, an index 0 or out of range (the message names the
        line).
    """
    text = data.decode("utf-8", errors="replace").lstrip("\ufeff")
    text = text.replace("\r\n", "\n").replace("\r", "\n").replace("\\\n", "")
    tok = tokenize(text.encode("utf-8"))
    lines = _lines(tok)
    v, vt, vn = _vertex_lines(label, tok, lines)
    corners = _corners(label, tok, lines, len(v))
    arrays, corner_vertex, vertex_of = _assemble(tok, lines, corners, v, vt, vn)
    with_vt = vt is not None and len(vt) > 0
    layout = FileLayout(
        positions=v, vertex_of=vertex_of, sizes=corners.sizes, corner_vertex=corner_vertex,
        corner_uv=corners.vt if with_vt else None, uv_values=vt if with_vt else None,
        corner_normal=corners.vn if len(vn) else None, normal_values=vn if len(vn) else None,
        text=text, v_lines=lines.line[lines.kind == _V], vn_lines=lines.line[lines.kind == _VN])
    return arrays._replace(layout=layout)


def _lines(tok: Tokens) -> _Lines:
    n = len(tok.start)
    head = np.ones(n, dtype=bool)
    head[1:] = tok.line[1:] != tok.line[:-1]
    first = np.flatnonzero(head)
    length = tok.end[first] - tok.start[first]
    chars = tok.buf[np.minimum(tok.start[first, None] + np.arange(6), max(len(tok.buf) - 1, 0))]
    kind = np.zeros(len(first), dtype=np.int64)
    for code, word in _KEYWORDS.items():
        k = len(word)
        kind[(length == k) & (chars[:, :k] == np.frombuffer(word, dtype=np.uint8)).all(axis=1)] = code
    return _Lines(kind, tok.line[first], first, np.diff(np.append(first, n)), np.cumsum(head) - 1)


def _vertex_lines(label: str, tok: Tokens, lines: _Lines) -> tuple[NDArray, NDArray | None, NDArray]:
    """Positions (nv, 3), UVs (nt, 2) (None if a ``vt`` line has one number) and normals (nn, 3)."""
    kind = lines.kind[lines.of_token]
    rank = np.arange(len(kind)) - lines.first[lines.of_token]
    chosen = np.flatnonzero((rank >= 1) & (rank <= _MOST[kind]))
    problems = []  # (line, token rank, message): the first in the file wins
    short = np.flatnonzero(np.isin(lines.kind, (_V, _VT, _VN)) & (lines.count - 1 < _LEAST[lines.kind]))
    if len(short):
        h = short[0]
        word = _KEYWORDS[lines.kind[h]].decode()
        problems.append((lines.line[h], -1, f"{word!r} needs {_LEAST[lines.kind[h]]} numbers, got "
                                            f"{tok.line_text(lines.line[h])!r}"))
    try:
        values = numbers(tok.buf, tok.start[chosen], tok.end[chosen])
    except NotANumber as bad:
        i = chosen[bad.index]
        problems.append((tok.line[i], rank[i], f"{tok.text(i)!r} is not a number "
                                               f"({tok.line_text(tok.line[i])!r})"))
        values = numbers(tok.buf, tok.start[chosen[: bad.index]], tok.end[chosen[: bad.index]])
    infinite = np.flatnonzero(~np.isfinite(values))
    if len(infinite):
        i = chosen[infinite[0]]
        problems.append((tok.line[i], rank[i], f"{_KEYWORDS[kind[i]].decode()} has a non-finite value "
                                               f"{tok.text(i)!r}"))
    if problems:
        line, _, message = min(problems)
        raise MeshError(f"{label}: line {line + 1}: {message}")
    of = kind[chosen]
    uv_numbers = np.minimum(lines.count[lines.kind == _VT] - 1, 2)
    vt = values[of == _VT].reshape(-1, 2) if uv_numbers.min(initial=2) == 2 else None
    return values[of == _V].reshape(-1, 3), vt, values[of == _VN].reshape(-1, 3)


def _corners(label: str, tok: Tokens, lines: _Lines, n_vertices: int) -> _Corners:
    """The face corners, checked in file order: corner count, corner form, indices."""
    faces = np.flatnonzero(lines.kind == _F)
    if len(faces) == 0:
        if n_vertices == 0:
            raise MeshError(f"{label}: not an OBJ mesh: no vertex ('v') or face ('f') lines")
        raise MeshError(f"{label}: the file has {n_vertices} vertices but no faces")
    sizes = lines.count[faces] - 1
    offsets = np.cumsum(sizes) - sizes
    face_of = np.repeat(np.arange(len(faces)), sizes)
    token = lines.first[faces][face_of] + 1 + np.arange(len(face_of)) - offsets[face_of]
    part_start, part_end, n_slashes = _corner_parts(tok, token)
    given = np.flatnonzero(part_end > part_start)  # parts, corner by corner, in file order
    index = np.full(len(part_start), -1, dtype=np.int64)
    problems = []  # (corner * 8 + stage, message): the first in the file wins

    def at(corner: int) -> str:
        f = face_of[corner]
        return f"{label}: face {f + 1} (line {lines.line[faces[f]] + 1})"

    few = np.flatnonzero(sizes < 3)
    if len(few):
        f = few[0]
        problems.append((offsets[f] * 8, f"{label}: face {f + 1} (line {lines.line[faces[f]] + 1}) has "
                                         f"{sizes[f]} corners; a face needs 3"))
    bad = np.flatnonzero((n_slashes > 2) | (part_end[::3] <= part_start[::3]))
    if len(bad):
        problems.append((bad[0] * 8 + 1, f"{at(bad[0])}: bad corner {tok.text(token[bad[0]])!r}"))
    try:
        values = numbers(tok.buf, part_start[given], part_end[given], np.int64)
    except NotANumber as nan:
        p = given[nan.index]
        part = tok.buf[part_start[p] : part_end[p]].tobytes().decode("utf-8", errors="replace")
        problems.append((p // 3 * 8 + 2 + p % 3, f"{at(p // 3)}: {part!r} is not an index "
                                                 f"(in {tok.text(token[p // 3])!r})"))
        values = numbers(tok.buf, part_start[given[: nan.index]], part_end[given[: nan.index]], np.int64)
    read = given[: len(values)]
    kind = read % 3 + 1
    face_line = lines.line[faces][face_of[read // 3]]
    totals = np.bincount(lines.kind, minlength=4)[kind]
    before = np.zeros(len(read), dtype=np.int64)  # lines of the kind before the face's line
    for k in (_V, _VT, _VN):
        before[kind == k] = np.searchsorted(lines.line[lines.kind == k], face_line[kind == k])
    wrong = np.flatnonzero((values == 0) | (values > totals) | ((values < 0) & (-values > before)))
    if len(wrong):
        w = wrong[0]
        what, whats = _WHAT[kind[w]]
        if values[w] == 0:
            message = f"refers to {what} 0; OBJ counts from 1"
        else:
            have = totals[w] if values[w] > 0 else before[w]
            shown = values[w]
            if abs(shown) >= np.iinfo(np.int64).max:  # too large for int64: say it as written
                shown = tok.buf[part_start[read[w]] : part_end[read[w]]].tobytes().decode()
            message = f"refers to {what} {shown}, but the file has {have} {whats}"
        problems.append((read[w] // 3 * 8 + 2 + read[w] % 3, f"{at(read[w] // 3)} {message}"))
    if problems:
        raise MeshError(min(problems)[1])
    index[read] = np.where(values > 0, values - 1, before + values)
    index = index.reshape(-1, 3)
    form = np.bincount(face_of, weights=np.count_nonzero(index >= 0, axis=1), minlength=len(faces))
    return _Corners(index[:, 0], index[:, 1], index[:, 2], sizes, form.astype(np.int64), lines.line[faces])


def _corner_parts(tok: Tokens, token: NDArray[np.int64]) -> tuple[NDArray, NDArray, NDArray]:
    """The byte ranges of the three parts v/vt/vn of each corner token (3 per corner, empty where
    not written), and the slashes each corner has."""
    start, end = tok.start[token], tok.end[token]
    slash = np.flatnonzero(tok.buf == ord("/"))
    owner = np.searchsorted(start, slash, side="right") - 1
    keep = (owner >= 0) & (slash < np.append(end, 0)[np.maximum(owner, 0)])
    slash, owner = slash[keep], owner[keep]
    nth = np.arange(len(owner)) - np.searchsorted(owner, owner)
    cut = [end.copy(), end.copy()]
    for k in (0, 1):
        cut[k][owner[nth == k]] = slash[nth == k]
    part_start = np.column_stack([start, cut[0] + 1, cut[1] + 1]).ravel()
    part_end = np.column_stack([cut[0], cut[1], end]).ravel()
    return part_start, part_end, np.bincount(owner, minlength=len(start))


def _assemble(tok: Tokens, lines: _Lines, corners: _Corners, v: NDArray, vt: NDArray | None,
              vn: NDArray) -> tuple[MeshArrays, NDArray[np.int64], NDArray[np.int64]]:
    """Split, number and triangulate the corners group by group, as trimesh does; also the loaded
    vertex of each corner (in the file's order) and the ``v`` line of each loaded vertex."""
    group = _material_groups(tok, lines, corners.line)
    _, first_face = np.unique(group, return_index=True)
    order = group[np.sort(first_face)]
    parts: list[tuple[NDArray, NDArray, NDArray | None, NDArray | None]] = []
    corner_vertex_all = np.empty(len(corners.v), dtype=np.int64)
    vertex_of = []
    offset = 0
    for g in order[::-1]:  # trimesh makes one mesh per group, the last group first
        faces = group == g
        mine = np.repeat(faces, corners.sizes)
        columns = [corners.v[mine]]
        with_uv = bool((corners.vt[mine] >= 0).all())
        with_normals = bool((corners.vn[mine] >= 0).all())
        columns += [corners.vt[mine]] * with_uv + [corners.vn[mine]] * with_normals
        corner_vertex, picks = split_corners(*columns)
        corner_vertex_all[mine] = corner_vertex + offset
        vertex_of.append(picks[0])
        uniform = len(np.unique(corners.form[faces])) == 1
        triangles = triangulate(corner_vertex, corners.sizes[faces], by_kind=uniform)
        uv = vt[picks[1]] if with_uv and vt is not None else None
        normals = vn[picks[-1]] if with_normals else None
        parts.append((v[picks[0]], triangles + offset, uv, normals))
        offset += len(picks[0])
    uvs = [p[2] for p in parts]
    normals = [p[3] for p in parts]
    arrays = MeshArrays(
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        None if any(u is None for u in uvs) else np.concatenate(uvs),
        None if any(n is None for n in normals) else np.concatenate(normals),
    )
    return arrays, corner_vertex_all, np.concatenate(vertex_of).astype(np.int64)


def _material_groups(tok: Tokens, lines: _Lines, face_line: NDArray) -> NDArray[np.int64]:
    """For each face, the ``usemtl`` name it falls under, as a number (0: none yet)."""
    mtl_line = lines.line[lines.kind == _USEMTL]
    if len(mtl_line) == 0:
        return np.zeros(len(face_line), dtype=np.int64)
    names: dict[str, int] = {}
    ids = np.array([names.setdefault(tok.line_text(ln)[6:].strip(), len(names) + 1) for ln in mtl_line])
    which = np.searchsorted(mtl_line, face_line) - 1
    return np.where(which >= 0, ids[np.maximum(which, 0)], 0)


def face_text(sizes: NDArray, columns: list[NDArray], pattern: str) -> str:
    """'f' lines of polygons: `sizes` (f,) corners per face, `columns` the 1-based indices per corner
    (one (c,) array per number in `pattern`, e.g. "%d/%d/%d", "%d//%d" or "%d")."""
    if len(sizes) == 0:
        return ""
    start = np.cumsum(sizes) - sizes
    fmt = np.full(int(np.sum(sizes)), " " + pattern, dtype=object)
    fmt[start] = "f " + pattern
    fmt[start + sizes - 1] += "\n"
    values = np.column_stack(columns).astype(np.int64).ravel().tolist()
    return "".join(fmt.tolist()) % tuple(values)


def _face_lines(mesh: Mesh) -> str:
    """The 'f' lines of a mesh written from its layout, the same for every frame: made once and kept
    on it. Each corner's ``v`` is its position, ``vt`` its UV, ``vn`` its loaded vertex (the normals
    are written one per loaded vertex, so hard edges stay hard)."""
    cached = getattr(mesh, "_proxygrid_obj_faces", None)
    if cached is None:
        layout = layout_of(mesh)
        columns = [layout.corner_position + 1]
        if layout.has_uv():
            columns.append(layout.corner_uv + 1)
        columns.append(layout.corner_vertex + 1)
        pattern = "%d/%d/%d" if len(columns) == 3 else "%d//%d"
        cached = face_text(layout.sizes, columns, pattern)
        object.__setattr__(mesh, "_proxygrid_obj_faces", cached)
    return cached


def _template_lines(layout: FileLayout) -> NDArray:
    """The file's lines as an object array, made once and kept on the layout."""
    cached = getattr(layout, "_proxygrid_lines", None)
    if cached is None:
        cached = np.array(layout.text.split("\n"), dtype=object)
        object.__setattr__(layout, "_proxygrid_lines", cached)
    return cached


def _rows(prefix: str, values: NDArray) -> list[str]:
    return text_rows(prefix, np.asarray(values, dtype=np.float64)).split("\n")[:-1]


def write_obj(fh: IO[bytes], mesh: Mesh, vertices: NDArray, normals: NDArray) -> None:
    """Write `mesh` as OBJ to `fh`, with positions `vertices` (n, 3) and vertex normals `normals`
    (n, 3) in its loaded vertex order, in the file's own numbering (`proxygrid.io.layout`).

    A mesh read from an OBJ file is written as that file with its ``v`` lines (all of them: a
    position no face uses keeps its rest value) and ``vn`` lines (the new normals, one per ``vn``
    line, the mean over the corners that use it) rewritten and every other line as it was: faces
    with their corner counts and ``v/vt/vn`` indices, ``vt``, groups, materials, comments. Other
    meshes are written from their layout: one ``v`` per position, ``vt`` per UV, ``vn`` per loaded
    vertex and one ``f`` per face.
    """
    layout = layout_of(mesh)
    positions = layout.file_positions(np.asarray(vertices, dtype=np.float64))
    if layout.text is not None and layout.v_lines is not None:
        lines = _template_lines(layout).copy()
        lines[layout.v_lines] = _rows("v ", positions)
        if layout.vn_lines is not None and len(layout.vn_lines) and layout.corner_normal is not None:
            lines[layout.vn_lines] = _rows("vn ", layout.normals_per_index(np.asarray(normals)))
        fh.write("\n".join(lines.tolist()).encode("utf-8"))
        return
    out = [f"# proxygrid: {len(positions)} vertices, {len(layout.sizes)} faces\n",
           f"o {mesh.name}\n", text_rows("v ", positions)]
    if layout.has_uv():
        out.append(text_rows("vt ", np.asarray(layout.uv_values, dtype=np.float64)))
    out.append(text_rows("vn ", np.asarray(normals, dtype=np.float64)))
    out.append(_face_lines(mesh))
    fh.write("".join(out).encode("utf-8"))
