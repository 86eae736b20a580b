"""PLY files (ASCII, binary little and big endian): read a triangle mesh from one, write a deformed
copy back exactly.

Reading follows the header, element by element, each read whole with numpy (one ``np.fromstring`` over
the ASCII text, a structured dtype over the binary bytes; no Python loop over rows or tokens):

- ``vertex``: x, y, z (any numeric type), nx, ny, nz as normals, and (texture_u, texture_v), (u, v)
  or (s, t) as UVs. ``face``: the list ``vertex_indices`` (or ``vertex_index``), and optionally a
  per-corner ``texcoord`` list (u, v for each corner). ``tristrips`` or ``triangle_strips``: an
  integer list (``vertex_indices``, or any other name) of strips where -1 restarts a strip
  (`strip_triangles`); their triangles follow the faces'. Other elements and properties are read past.
- Vertices are kept as stored. Per-corner texcoords split a position that carries several UVs into
  one vertex per distinct position/UV pair (UVs compared to 1e-8), numbered as trimesh numbers them
  (`split_corners`), so that loading stays what it was; each copy keeps its position's normal.
- Faces: the triangles, then every quad's (a, b, c), then every quad's (c, d, a), then the fans
  (a, i, i + 1) of larger polygons (`triangulate`, trimesh's order).
- In a binary file a list has one length per element, that of its first row (as trimesh reads it);
  a row of another length, like missing or extra bytes, is reported as not matching the header.
  Triangle strips are the exception: their element has a few rows of long lists, read row by row.
- Bad input is one MeshError naming the file and what does not match the header.

Writing: binary little endian (or ASCII), double x y z nx ny nz (s t) per vertex and uchar/int
triangle lists; ASCII numbers are the shortest decimals that read back to the same float64.
"""

from __future__ import annotations

from typing import IO, TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._errors import MeshError
from ._meshfile import MeshArrays, NotANumber, numbers, split_corners, strip_triangles, text_rows, tokenize, triangulate
from .._validate import mesh_array, mesh_faces
from .layout import FileLayout, layout_of

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = ["read_ply", "write_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "int64": "i8", "uint64": "u8", "float16": "f2", "float": "f4", "float32": "f4",
    "double": "f8", "float64": "f8",
}
_FORMATS = {"ascii": "<", "binary_little_endian": "<", "binary_big_endian": ">"}
_UV_NAMES = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))
#: The elements that hold triangle strips.
_STRIPS = ("tristrips", "triangle_strips")
#: Per-corner texcoords closer than this are one UV (trimesh's merge tolerance, as 8 digits).
_UV_DIGITS = 8


class _Property(NamedTuple):
    name: str
    type: np.dtype  # of the value, or of a list's items
    count: np.dtype | None  # of a list's length; None for one value per row


class _Element(NamedTuple):
    name: str
    rows: int
    properties: list[_Property]


class _Header(NamedTuple):
    format: str
    size: int  # bytes up to the data
    elements: list[_Element]

    def describe(self) -> str:
        plural = {"vertex": "vertices", "face": "faces", "edge": "edges"}
        return ", ".join(f"{e.rows} {plural.get(e.name, e.name)}" for e in self.elements)


class _Column(NamedTuple):
    """One property of an element: its values, and for a list the length of each row's list."""

    values: NDArray  # (rows,) for one value per row; the lists one after another otherwise
    counts: NDArray[np.int64] | None


def read_ply(label: str, data: bytes) -> MeshArrays:
    """The mesh in the PLY file contents `data`, ASCII or binary; `label` names the file in messages.

    Returns
    -------
    MeshArrays
        The stored vertices (split where per-corner texcoords differ), triangles, UVs, normals.

    Raises
    ------
    MeshError
        Not a PLY file, a bad header, data that does not match the header (truncated, extra, not
        numbers), no vertices or faces, a face with fewer than 3 corners, NaN or inf, an index out
        of range.
    """
    header = _header(label, data)
    if header.format == "ascii":
        elements = _read_ascii(label, header, data[header.size :])
    else:  # read in place: a view of the file's bytes, not a copy of them
        elements = _read_binary(label, header, memoryview(data)[header.size :])
    return _mesh(label, header, elements)


def _header(label: str, data: bytes) -> _Header:
    if not data.startswith(b"ply"):
        raise MeshError(f"{label}: not a PLY file (it does not start with 'ply')")
    end = data.find(b"end_header")
    if end < 0:
        raise MeshError(f"{label}: the PLY header is incomplete (no 'end_header')")
    stop = data.find(b"\n", end)
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str, str | None]]]] = []
    for line in data[:end].decode("ascii", errors="replace").splitlines()[1:]:
        tokens = line.split()
        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format" and len(tokens) >= 2:
            fmt = tokens[1]
        elif tokens[0] == "element" and len(tokens) == 3 and tokens[2].lstrip("+").isdigit():
            if any(e[0] == tokens[1] for e in elements):
                raise MeshError(f"{label}: the PLY header declares the element {tokens[1]!r} twice")
            elements.append((tokens[1], int(tokens[2]), []))
        elif tokens[0] == "property" and elements and (prop := _property(tokens)) is not None:
            if any(p[0] == prop[0] for p in elements[-1][2]):
                raise MeshError(f"{label}: the PLY header declares the {elements[-1][0]} property "
                                f"{prop[0]!r} twice")
            elements[-1][2].append(prop)
        elif tokens[0] in ("element", "property"):
            raise MeshError(f"{label}: bad PLY header line {line.strip()!r}")
    if fmt not in _FORMATS:
        raise MeshError(f"{label}: unknown PLY format {fmt!r}")
    vertex = next((props for name, _, props in elements if name == "vertex"), [])
    if not {"x", "y", "z"} <= {prop[0] for prop in vertex}:
        raise MeshError(f"{label}: the PLY header declares no vertex x, y, z properties")
    order = _FORMATS[fmt]

    def dtype(name: str | None) -> np.dtype | None:
        return None if name is None else np.dtype(order + _TYPES[name])

    return _Header(fmt, len(data) if stop < 0 else stop + 1, [
        _Element(name, rows, [_Property(p, dtype(t), dtype(c)) for p, t, c in props])
        for name, rows, props in elements
    ])


def _property(tokens: list[str]) -> tuple[str, str, str | None] | None:
    """(name, type, list length type or None) of a header line 'property ...', None if malformed."""
    if len(tokens) == 3 and tokens[1] in _TYPES:
        return tokens[2], tokens[1], None
    if len(tokens) == 5 and tokens[1] == "list" and tokens[2] in _TYPES and tokens[3] in _TYPES:
        return tokens[4], tokens[3], tokens[2]
    return None


def _read_ascii(label: str, header: _Header, body: bytes) -> dict[str, dict[str, _Column]]:
    """Each element's columns from the text after the header: one data line per row."""
    tok = tokenize(body.replace(b"\r\n", b"\n").replace(b"\r", b"\n"))
    head = np.ones(len(tok.start), dtype=bool)
    head[1:] = tok.line[1:] != tok.line[:-1]
    first = np.flatnonzero(head)  # the first token of each data line (blank lines do not count)
    width = np.diff(np.append(first, len(tok.start)))
    expected = sum(e.rows for e in header.elements)
    if len(first) < expected:
        raise MeshError(f"{label}: the PLY is truncated: its header declares {expected} data lines "
                        f"({header.describe()}), the file has {len(first)}")
    if len(first) > expected:
        raise MeshError(f"{label}: the PLY has {len(first) - expected} data lines more than its header "
                        f"declares ({header.describe()})")
    bad = None
    try:
        values = numbers(tok.buf, tok.start, tok.end)
    except NotANumber as nan:
        bad = nan.index
        values = numbers(tok.buf, tok.start[:bad], tok.end[:bad])
    bad_line = len(first) if bad is None else int(np.cumsum(head)[bad] - 1)
    out = {}
    row = 0
    for element in header.elements:
        if bad_line < row + element.rows:  # its numbers are checked before its widths
            raise MeshError(f"{label}: {element.name} {bad_line - row} (data line {bad_line + 1}): "
                            f"{tok.text(bad)!r} is not a number")
        lines = slice(row, row + element.rows)
        out[element.name] = _ascii_element(label, element, values, first[lines], width[lines], row)
        row += element.rows
    return out


def _ascii_element(label: str, element: _Element, values: NDArray, first: NDArray, width: NDArray,
                   row: int) -> dict[str, _Column]:
    """The columns of one element from its data lines (first token index and width of each)."""
    props = element.properties
    where = f"{label}: {element.name}"
    if all(p.count is None for p in props):
        wrong = np.flatnonzero(width != len(props))
        if len(wrong):
            i = wrong[0]
            raise MeshError(f"{where} {i} (data line {row + i + 1}) has {width[i]} values, the header "
                            f"declares {len(props)} properties")
    elif len(props) == 1:
        declared = _counts(values[first]) if len(first) else first
        wrong = np.flatnonzero(width != declared + 1)
        if len(wrong):
            i = wrong[0]
            raise MeshError(f"{where} {i} (data line {row + i + 1}) says it has {declared[i]} entries "
                            f"but lists {width[i] - 1} (truncated or malformed)")
    last = max(len(values) - 1, 0)
    used = np.zeros(len(first), dtype=np.int64)
    short = np.zeros(len(first), dtype=bool)
    columns = {}
    for p in props:  # the values of every row in one step per property
        at = first + used
        short |= used >= width
        if p.count is None:
            columns[p.name] = _Column(_typed(where, p, values[np.minimum(at, last)], None, row), None)
            used += 1
            continue
        counts = _counts(values[np.minimum(at, last)])
        over = (counts < 0) | (counts >= width - used)  # not a length, or longer than the row
        short |= over
        counts[over] = 0
        spans = np.cumsum(counts) - counts
        items = np.repeat(at + 1, counts) + np.arange(int(counts.sum())) - np.repeat(spans, counts)
        columns[p.name] = _Column(_typed(where, p, values[np.minimum(items, last)], counts, row), counts)
        used += 1 + counts
    wrong = np.flatnonzero(short | (used != width))
    if len(wrong):
        i = wrong[0]
        raise MeshError(f"{where} {i} (data line {row + i + 1}) has {width[i]} values, which do not "
                        f"match its properties ({', '.join(p.name for p in props)})")
    return columns


def _typed(where: str, prop: _Property, values: NDArray, counts: NDArray | None, row: int) -> NDArray:
    """`values` in the property's type (truncated toward zero for integers, as numpy casts); a
    MeshError naming the row if an integer property holds NaN or inf."""
    if prop.type.kind in "iu":
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            i = int(bad[0] if counts is None else np.searchsorted(np.cumsum(counts), bad[0], side="right"))
            raise MeshError(f"{where} {i} (data line {row + i + 1}): {prop.name} holds {values[bad[0]]}, "
                            "not an integer")
    return values.astype(prop.type)


def _counts(values: NDArray) -> NDArray[np.int64]:
    """List lengths read as numbers: truncated to integers, -1 where not a count at all."""
    ok = np.isfinite(values) & (values >= 0) & (values < 2**31)
    return np.where(ok, values, -1).astype(np.int64)


def _read_binary(label: str, header: _Header, body: bytes) -> dict[str, dict[str, _Column]]:
    """Each element's columns from the bytes after the header, lists sized by their first row."""
    out = {}
    offset = 0
    for element in header.elements:
        if element.name in _STRIPS:
            out[element.name], offset = _binary_rows(label, element, body, offset)
            continue
        dtype, lengths = _row_dtype(element, body, offset)
        if dtype is None or offset + element.rows * dtype.itemsize > len(body):
            raise _binary_mismatch(label, header, len(body))
        if dtype.itemsize == 0:  # an element without properties takes no bytes
            table = np.zeros(element.rows, dtype=dtype)
        else:
            table = np.frombuffer(body, dtype=dtype, count=element.rows, offset=offset)
        columns = {}
        for j, p in enumerate(element.properties):
            if p.count is None:
                columns[p.name] = _Column(table[f"p{j}"], None)
                continue
            counts = table[f"n{j}"].astype(np.int64)
            if (counts != lengths[j]).any():
                raise _binary_mismatch(label, header, len(body))
            columns[p.name] = _Column(table[f"p{j}"].reshape(-1), counts)
        out[element.name] = columns
        offset += element.rows * dtype.itemsize
    if offset != len(body):
        raise _binary_mismatch(label, header, len(body))
    return out


def _binary_rows(label: str, element: _Element, body: bytes, offset: int) -> tuple[dict[str, _Column], int]:
    """The columns of an element whose lists change length from row to row (triangle strips: a few
    rows, each read whole), and the offset after it."""
    rows = []
    for i in range(element.rows):
        dtype, _ = _row_dtype(element._replace(rows=1), body, offset)
        if dtype is None or offset + dtype.itemsize > len(body):
            raise MeshError(f"{label}: {element.name} {i}: the binary PLY is truncated (the row runs past "
                            "the end of the file)")
        rows.append(np.frombuffer(body, dtype=dtype, count=1, offset=offset) if dtype.itemsize
                    else np.zeros(1, dtype=dtype))
        offset += dtype.itemsize
    columns = {}
    for j, p in enumerate(element.properties):
        values = np.concatenate([r[f"p{j}"].reshape(-1) for r in rows] or [np.empty(0, p.type)])
        counts = None if p.count is None else np.array([r[f"n{j}"][0] for r in rows], dtype=np.int64)
        columns[p.name] = _Column(values, counts)
    return columns, offset


def _row_dtype(element: _Element, body: bytes, offset: int) -> tuple[np.dtype | None, dict[int, int]]:
    """The structured dtype of one row, its lists as long as in the first row (None if that row is
    cut off), and those lengths by property number."""
    fields: list[tuple] = []
    lengths = {}
    at = offset
    for j, p in enumerate(element.properties):
        if p.count is None:
            fields.append((f"p{j}", p.type))
            at += p.type.itemsize
            continue
        if element.rows == 0:
            n = 0
        elif at + p.count.itemsize > len(body):
            return None, lengths
        else:
            n = int(np.frombuffer(body, dtype=p.count, count=1, offset=at)[0])
            if n < 0 or at + p.count.itemsize + n * p.type.itemsize > len(body):
                return None, lengths  # not a length, or a first row longer than the file
        lengths[j] = n
        fields += [(f"n{j}", p.count), (f"p{j}", p.type, (n,))]
        at += p.count.itemsize + n * p.type.itemsize
    return np.dtype(fields), lengths


def _binary_mismatch(label: str, header: _Header, body: int) -> MeshError:
    """How a binary PLY differs from its header: truncated (lists counted as triangles, the least
    they can hold), extra bytes after list-free elements, or list data that does not fit."""
    need = 0
    for element in header.elements:
        lists = [p for p in element.properties if p.count is not None]
        need += element.rows * sum(
            p.type.itemsize if p.count is None else p.count.itemsize + 3 * p.type.itemsize
            for p in element.properties
        )
        if body < need:
            return MeshError(
                f"{label}: the binary PLY is truncated: its header declares {header.describe()}, "
                f"which needs at least {need} bytes of data, the file has {body}"
            )
        if lists:
            return MeshError(
                f"{label}: the binary PLY face data does not match its header: the file is truncated "
                "or has extra bytes, or its faces mix polygon sizes (binary PLY lists are read with "
                "the length of their first row)"
            )
    return MeshError(f"{label}: the binary PLY has {body - need} bytes more than its header declares "
                     f"({header.describe()})")


def _mesh(label: str, header: _Header, elements: dict[str, dict[str, _Column]]) -> MeshArrays:
    """Vertices, triangles, UVs and normals from the elements read."""
    vertex = elements["vertex"]
    n = next(e.rows for e in header.elements if e.name == "vertex")
    if n == 0:
        raise MeshError(f"{label}: not a mesh: no vertices and faces found")
    face = elements.get("face", {})
    index = next((face[k] for k in ("vertex_indices", "vertex_index") if k in face),
                 next(iter(face.values())) if len(face) == 1 else None)
    strips = [_strips(label, e.name, elements[e.name], n) for e in header.elements if e.name in _STRIPS]
    strips = np.concatenate(strips) if strips else np.empty((0, 3), dtype=np.int64)
    if not len(strips) and (index is None or index.counts is None or not (index.counts >= 3).any()):
        raise MeshError(f"{label}: the file has vertices but no faces")
    if index is None or index.counts is None:  # strips only
        index = _Column(np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64))
    sizes = index.counts
    short = np.flatnonzero(sizes < 3)
    if len(short):
        raise MeshError(f"{label}: face {short[0]} has {sizes[short[0]]} corners; a face needs 3")
    vertices = mesh_array(label, "vertices", np.column_stack([vertex[c].values for c in "xyz"]), 3,
                          item="vertex")
    corners = index.values.astype(np.int64)
    triangles = triangulate(corners, sizes, by_kind=True)
    faces = mesh_faces(label, np.concatenate([triangles, strips]) if len(strips) else triangles, n,
                       owner="the file", copy=False)
    del triangles
    normals = _scalars(vertex, ("nx", "ny", "nz"))
    texcoord = face.get("texcoord")
    if texcoord is not None and len(strips):
        raise MeshError(f"{label}: the file has per-corner texcoords and triangle strips, which carry none")
    all_sizes = np.concatenate([sizes, np.full(len(strips), 3, dtype=np.int64)]).astype(np.int64)
    if texcoord is None or texcoord.counts is None:
        uv = next((uv for names in _UV_NAMES if (uv := _scalars(vertex, names)) is not None), None)
        at = np.concatenate([corners, strips.ravel()]) if len(strips) else corners
        layout = FileLayout(vertices, np.arange(n, dtype=np.int64), all_sizes, at,
                            corner_uv=None if uv is None else at, uv_values=uv,
                            corner_normal=None if normals is None else at, normal_values=normals,
                            uv_per_corner=False)
        return MeshArrays(vertices, faces, uv, normals, layout)
    odd = np.flatnonzero(texcoord.counts != 2 * sizes)
    if len(odd):
        raise MeshError(f"{label}: face {odd[0]} has {sizes[odd[0]]} corners but {texcoord.counts[odd[0]]} "
                        "texcoord values (two per corner)")
    corner_uv = texcoord.values.reshape(-1, 2)
    infinite = np.flatnonzero(~np.isfinite(corner_uv).all(axis=1))
    if len(infinite):
        f = np.searchsorted(np.cumsum(sizes), infinite[0], side="right")
        raise MeshError(f"{label}: face {f} has a texcoord that is not finite {tuple(corner_uv[infinite[0]])}")
    # one UV per distinct value to 8 digits, numbered and rounded as trimesh.grouping does it
    digits = np.round(np.clip(corner_uv * 10**_UV_DIGITS - 1e-6, -9e18, 9e18)).astype(np.int64)
    _, first, uv_id = np.unique(digits[:, ::-1], axis=0, return_index=True, return_inverse=True)
    corner_vertex, (pick, pick_uv) = split_corners(corners, uv_id.reshape(-1))
    uv = corner_uv[first][pick_uv].astype(np.float64)
    layout = FileLayout(vertices, pick, all_sizes, corner_vertex, corner_uv=corner_vertex, uv_values=uv,
                        corner_normal=None if normals is None else corners, normal_values=normals)
    return MeshArrays(
        vertices[pick],
        triangulate(corner_vertex, sizes, by_kind=True),
        uv,
        None if normals is None else normals[pick],
        layout,
    )


def _strips(label: str, name: str, columns: dict[str, _Column], n: int) -> NDArray[np.int64]:
    """The triangles of the strips element `name`: its list ``vertex_indices`` (or ``vertex_index``,
    or else its first integer list), -1 (or an unsigned type's largest value) restarting a strip."""
    lists = {k: c for k, c in columns.items() if c.counts is not None}
    integer = [k for k, c in lists.items() if c.values.dtype.kind in "iu"]
    key = next((k for k in ("vertex_indices", "vertex_index") if k in lists),
               integer[0] if integer else next(iter(lists), None))
    if key is None:
        raise MeshError(f"{label}: {name} has no list property (the strips' vertex indices)")
    strip = lists[key]
    if strip.values.dtype.kind not in "iu":
        raise MeshError(f"{label}: {name}: {key} is a list of {strip.values.dtype.name}, not of integers")
    values = strip.values.astype(np.int64)
    if strip.values.dtype.kind == "u":
        values[strip.values == np.iinfo(strip.values.dtype).max] = -1
    bad = np.flatnonzero((values < -1) | (values >= n))
    if len(bad):
        row = int(np.searchsorted(np.cumsum(strip.counts), bad[0], side="right"))
        raise MeshError(f"{label}: {name} {row} refers to vertex {values[bad[0]]}, but the file has {n} "
                        f"vertices ({len(bad)} of its {len(values)} indices are out of range)")
    return strip_triangles(values, strip.counts)


def _scalars(columns: dict[str, _Column], names: tuple[str, ...]) -> NDArray[np.float64] | None:
    """The one-value-per-row properties `names` side by side as float64, or None if one is missing."""
    if not all(k in columns and columns[k].counts is None for k in names):
        return None
    return np.column_stack([columns[k].values for k in names]).astype(np.float64)


def write_ply(fh: IO[bytes], mesh: Mesh, vertices: NDArray, normals: NDArray, *, binary: bool | None) -> None:
    """Write `mesh` as PLY to `fh`, with positions `vertices` (n, 3) and vertex normals `normals`
    (n, 3) in its loaded vertex order, in the file's own numbering (`proxygrid.io.layout`).

    The vertex element has the file's positions in its order (double x y z nx ny nz, and s t when
    the UVs are per position); the face element its faces as written (uchar/int lists, quads and
    polygons kept), with a per-corner double ``texcoord`` list when the UVs are per corner.
    ``binary=None`` writes binary little endian unless the faces mix corner counts: binary PLY
    readers (trimesh's, ours) read a list with the length of its first row, so those are ASCII.
    """
    layout = layout_of(mesh)
    positions = layout.file_positions(np.asarray(vertices, dtype=np.float64))
    sizes = layout.sizes
    uniform = len(sizes) == 0 or bool((sizes == sizes[0]).all())
    binary = uniform if binary is None else binary
    per_corner = layout.has_uv() and layout.uv_per_corner
    columns = [positions, layout.position_normals(np.asarray(normals, dtype=np.float64))]
    names = ["x", "y", "z", "nx", "ny", "nz"]
    if mesh.uv is not None and not per_corner:
        uv = np.zeros((len(positions), 2))
        uv[layout.vertex_of] = mesh.uv
        columns.append(uv)
        names += ["s", "t"]
    table = np.column_stack(columns).astype(np.float64)
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        f"comment proxygrid: {mesh.name}",
        f"element vertex {len(table)}",
        *[f"property double {name}" for name in names],
        f"element face {len(sizes)}",
        "property list uchar int vertex_indices",
        *(["property list uchar double texcoord"] if per_corner else []),
        "end_header",
    ]
    fh.write(("\n".join(header) + "\n").encode("ascii"))
    corners = layout.corner_position
    texcoords = np.asarray(layout.uv_values, dtype=np.float64)[layout.corner_uv] if per_corner else None
    if binary:
        fh.write(table.astype("<f8").tobytes())
        fh.write(_binary_faces(sizes, corners, texcoords))
    else:
        fh.write(text_rows("", table).encode("ascii"))
        fh.write(_ascii_faces(sizes, corners, texcoords).encode("ascii"))


def _by_size(sizes: NDArray, corners: NDArray, texcoords: NDArray | None):
    """For each distinct corner count k: (k, the faces that have it, their (f_k, k) corners and their
    (f_k, 2k) texcoords or None); one pass per distinct count, not per face."""
    start = np.cumsum(sizes) - sizes
    for k in np.unique(sizes):
        faces = np.flatnonzero(sizes == k)
        at = start[faces][:, None] + np.arange(k)
        yield int(k), faces, corners[at], None if texcoords is None else texcoords[at].reshape(len(faces), -1)


def _binary_faces(sizes: NDArray, corners: NDArray, texcoords: NDArray | None) -> bytes:
    """The face rows, binary little endian (faces of several corner counts each in their place)."""
    if len(sizes) == 0:
        return b""
    width = 1 + 4 * sizes + (0 if texcoords is None else 1 + 16 * sizes)
    offset = np.cumsum(width) - width
    out = np.empty(int(width.sum()), dtype=np.uint8)
    for k, faces, rows_corners, rows_tex in _by_size(sizes, corners, texcoords):
        fields = [("n", "u1"), ("i", "<i4", (k,))]
        if rows_tex is not None:
            fields += [("tn", "u1"), ("t", "<f8", (2 * k,))]
        rows = np.empty(len(faces), dtype=fields)
        rows["n"] = k
        rows["i"] = rows_corners
        if rows_tex is not None:
            rows["tn"] = 2 * k
            rows["t"] = rows_tex
        w = rows.dtype.itemsize
        out[offset[faces][:, None] + np.arange(w)] = rows.view(np.uint8).reshape(len(faces), w)
    return out.tobytes()


def _ascii_faces(sizes: NDArray, corners: NDArray, texcoords: NDArray | None) -> str:
    """The face rows as text, 'k i1 .. ik' (and '2k u1 v1 .. uk vk'), each face in its place."""
    if len(sizes) == 0:
        return ""
    lines = np.empty(len(sizes), dtype=object)
    for k, faces, rows_corners, rows_tex in _by_size(sizes, corners, texcoords):
        text = text_rows(f"{k} ", rows_corners, "%d")
        if rows_tex is not None:
            tex = text_rows(f" {2 * k} ", rows_tex).split("\n")[:-1]
            lines[faces] = np.array(text.split("\n")[:-1], dtype=object) + np.array(tex, dtype=object)
        else:
            lines[faces] = text.split("\n")[:-1]
    return "\n".join(lines.tolist()) + "\n"
