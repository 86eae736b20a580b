"""PC2 point caches (POINTCACHE2, as read by Blender's Mesh Cache modifier, 3ds Max and Maya).

Layout, little endian: a 32-byte header, ``char[12] "POINTCACHE2\\0"``, ``int32 version = 1``,
``int32 points``, ``float32 start frame``, ``float32 sample rate`` (frames per sample: 1),
``int32 samples``; then ``samples`` blocks of ``points`` x 3 float32, one per frame. The points are
the input file's own positions in its order (`proxygrid.io.layout`): the cache applies to the rest mesh
written next to it, ``<mesh>.obj`` (the input's own numbering too).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import atomic as _atomic
from .._errors import MeshError, ProxygridError
from .frame_writers import FrameWriter, cache_path, rest_mesh_path
from .layout import layout_of

__all__ = ["HEADER", "Pc2Cache"]

#: The header's fields, in order.
HEADER = np.dtype([("signature", "S12"), ("version", "<i4"), ("points", "<i4"), ("start", "<f4"),
                   ("rate", "<f4"), ("samples", "<i4")])
SIGNATURE = b"POINTCACHE2\0"


class Pc2Cache(FrameWriter):
    """Streams the frames into a temporary file; ``close`` writes the header's sample count, the rest
    mesh, and moves the cache into place."""

    def __init__(self, out: Path, mesh: Any, entry: Any, **options: Any) -> None:
        super().__init__(out, mesh, entry, **options)
        self.path = cache_path(self.out, self.name, entry)
        self.layout = layout_of(mesh)
        self._tmp = _atomic.temp_path(self.path)
        self._fh = open(self._tmp, "xb")  # noqa: SIM115 (held open over the run)
        self._fh.write(bytes(HEADER.itemsize))
        self._first: int | None = None
        self._count = 0

    def add(self, number: int, vertices: np.ndarray) -> Path:
        if self._first is not None and number != self._first + self._count:
            raise ProxygridError(f"{self.path}: a point cache holds consecutive frames; frame {number} "
                                 f"follows {self._first + self._count - 1}")
        if self._first is None:
            self._first = number
        points = self.layout.file_positions(self.mesh._check_shape(vertices, "vertices", str(self.path)))
        self._fh.write(points.astype("<f4").tobytes())
        self._count += 1
        return self.path

    def close(self) -> list[Path]:
        from .files import save_mesh

        header = np.zeros((), dtype=HEADER)
        header["signature"], header["version"] = SIGNATURE, 1
        header["points"], header["start"] = len(self.layout.positions), float(self._first or 0)
        header["rate"], header["samples"] = 1.0, self._count
        try:
            self._fh.seek(0)
            self._fh.write(header.tobytes())
            self._fh.flush()
            self._fh.close()
            rest = save_mesh(rest_mesh_path(self.path), self.mesh)
            _atomic.commit(self._tmp, self.path)
        except OSError as exc:
            self.abort()
            raise MeshError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        except BaseException:
            self.abort()
            raise
        self.written = [self.path, rest]
        return self.written

    def abort(self) -> None:
        self._fh.close()
        self._tmp.unlink(missing_ok=True)
