"""The run record: what a finished run leaves in its folder so that its frames can be drawn again.

``proxygrid run`` (and ``deform``, ``demo``, each case of ``sweep``) writes
``DIR/<mesh name>.run.json`` once every frame is written: the input mesh (its path and a digest of
its bytes), the frame files, the frame rate, the forces (their constructor fields, keyframes
included) and the render options the run was given (its scene file's ``[render]`` table and the
render flags), whether it rendered or not. ``proxygrid render DIR`` reads it (`read_run_record`) and
draws the frames with the same camera and options as ``--render`` would have. The record holds no
times, so a run repeated gives the same record, byte for byte.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._errors import ProxygridError

__all__ = ["RECORD_SUFFIX", "RunRecord", "read_run_record", "record_path", "write_run_record"]

#: The record's file name after the mesh name.
RECORD_SUFFIX = ".run.json"
#: The record's layout version.
VERSION = 1
#: The Force fields a record keeps (its constructor's arguments).
FORCE_FIELDS = ("center", "direction", "magnitude", "force_radius", "deform_radius", "kind", "end")


def record_path(out: Path, name: str) -> Path:
    """DIR/<name>.run.json."""
    return Path(out) / f"{name}{RECORD_SUFFIX}"


def digest(path: Path) -> str:
    """The sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_run_record(job: Any, scene: Any, name: str) -> None:
    """Write the record of a finished `proxygrid.cli.job.Job` atomically into its folder."""
    from ..cli.report import write_json

    frames = None if job.frames is None else [int(job.frames[0]), int(job.frames[1])]
    write_json(record_path(job.out, name), {
        "proxygrid_run": VERSION,
        "command": job.command,
        "mesh": str(Path(job.mesh).resolve()),
        "mesh_sha256": digest(job.mesh),
        "name": name,
        "format": job.format,
        "frames": frames,
        "static_frame": int(job.static_frame),
        "fps": float(scene.fps),
        "forces": [{key: getattr(f, key) for key in FORCE_FIELDS} for f in scene.forces],
        "render": dict(job.look or {}),
    })


@dataclass(frozen=True)
class RunRecord:
    """A run record read back: the folder, the input mesh, the frames and how to draw them."""

    path: Path
    mesh: Path
    name: str
    format: str
    frames: tuple[int, int] | None  # None: a static deformation
    static_frame: int  # the frame a static deformation shows
    fps: float
    forces: list[Any]  # Force
    render: dict[str, Any]

    def frame_files(self) -> list[tuple[int | None, Path]]:
        """(frame number or None for the static deformation, its mesh file), in order."""
        from ..io.frame_writers import frame_path

        folder = self.path.parent
        if self.frames is None:
            return [(None, frame_path(folder, self.name, None, self.format))]
        return [(k, frame_path(folder, self.name, k, self.format)) for k in range(self.frames[0], self.frames[1] + 1)]


def _find(folder: Path) -> Path:
    if not folder.is_dir():
        raise ProxygridError(f"{folder}: " + ("no such folder" if not folder.exists() else "is not a folder"))
    found = sorted(folder.glob(f"*{RECORD_SUFFIX}"))
    if not found:
        raise ProxygridError(f"{folder}: holds no run record (*{RECORD_SUFFIX}); it is written when a run "
                             "(proxygrid run, deform or demo) has written all its frames")
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise ProxygridError(f"{folder}: holds the records of several runs ({names}); pass --name MESH")
    return found[0]


def read_run_record(folder: Path, name: str | None = None) -> RunRecord:
    """The run record in ``folder`` (the only one, or the one of mesh ``name``); its mesh checked.

    Raises
    ------
    ProxygridError
        No record, several without ``name``, a broken record, a mesh missing or changed since the run.
    """
    from ..model import Force

    folder = Path(folder)
    path = _find(folder) if name is None else record_path(folder, name)
    if not path.is_file():
        raise ProxygridError(f"{path}: no such run record")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("proxygrid_run") != VERSION:
            raise ValueError(f"not a version {VERSION} run record")
        mesh = Path(data["mesh"])
        frames = None if data["frames"] is None else (int(data["frames"][0]), int(data["frames"][1]))
        forces = [Force(**f) for f in data["forces"]]
        fields = (str(data["name"]), str(data["format"]), int(data["static_frame"]), float(data["fps"]),
                  dict(data["render"]))
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise ProxygridError(f"{path}: not a readable run record: {' '.join(str(err).split())}") from None
    if not mesh.is_file():
        raise ProxygridError(f"{path}: the run's mesh {mesh} is gone")
    if digest(mesh) != data.get("mesh_sha256"):
        raise ProxygridError(f"{path}: the run's mesh {mesh} has changed since the run")
    name, fmt, static_frame, fps, render = fields
    return RunRecord(path, mesh, name, fmt, frames, static_frame, fps, forces, render)
