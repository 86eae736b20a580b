"""What a command says about its run: the progress bar, the stats records, the summary and the JSON.

A frame's stats and a run's summary (dicts, or the records of `proxygrid.stats`) are read in
`record` only, by item access.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

from .._warn import key_of
from .options import PROG, CommandError
from ..stats import FrameStats, RunSummary

#: Runs of at least this many frames show a progress bar (on a terminal, without --quiet).
PROGRESS_MIN_FRAMES = 5
#: Progress lines (stderr not a terminal) come at most this often, in seconds.
PROGRESS_LINE_SECONDS = 1.0
#: The keys of a frame's stats and of a run's summary, in the order they are reported.
FRAME_KEYS = tuple(f.name for f in fields(FrameStats))
SUMMARY_KEYS = tuple(f.name for f in fields(RunSummary))
#: The counts a frame and a run report.
COUNTS = ("solves", "factorizations", "substeps")


def progress(total: int, quiet: bool, desc: str) -> Any:
    """A tqdm bar on a terminal's stderr, plain `ProgressLines` on any other stderr (a farm's log, a
    pipe), or None (quiet, or too few frames)."""
    if quiet or total < 2:
        return None
    if not sys.stderr.isatty():
        return ProgressLines(total, desc)
    if total < PROGRESS_MIN_FRAMES:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, file=sys.stderr, dynamic_ncols=True, leave=False)


class ProgressLines:
    """Progress as plain lines on stderr, for a stderr that is not a terminal:
    ``proxygrid: spot: frame 12 of 40 (30 %), elapsed 3.1 s, about 7.2 s left``.

    A line for the first frame, then at most one every PROGRESS_LINE_SECONDS, and one for the last;
    between, a line as soon as that time has passed, so a run whose tenth of the frames takes
    longer than that gets a line at least every 10 % of them.
    """

    def __init__(self, total: int, desc: str, clock: Any = time.monotonic) -> None:
        self.total, self.desc, self.clock = total, desc, clock
        self.done = 0
        self.started = clock()
        self.last: float | None = None

    def update(self, n: int = 1) -> None:
        self.done += n
        now = self.clock()
        final = self.done >= self.total
        if self.last is not None and not final and now - self.last < PROGRESS_LINE_SECONDS:
            return
        self.last = now
        elapsed = now - self.started
        left = elapsed / self.done * (self.total - self.done)
        print(f"{PROG}: {self.desc}: frame {self.done} of {self.total} ({100 * self.done // self.total} %), "
              f"elapsed {elapsed:.1f} s, about {left:.1f} s left", file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def record(stats: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    """The values under ``keys`` that a frame's stats or a run's summary holds, as a plain dict.

    Parameters
    ----------
    stats : dict or proxygrid.stats.FrameStats or proxygrid.stats.RunSummary
    keys : tuple of str

    Returns
    -------
    dict
        Unset values (None) of keys that are not always there (``render``) are left out.
    """
    out = {key: stats[key] for key in keys if key in stats}
    if out.get("render", "") is None:
        del out["render"]
    return out


def frame_record(stats: Any) -> dict[str, Any]:
    """A frame's stats for JSON: the proxy grids in use become their shape, spacing, active nodes."""
    out = record(stats, FRAME_KEYS)
    if "grids" in out:
        out["grids"] = [_grid_record(g) for g in out["grids"]]
    return out


def _grid_record(grid: Any) -> dict[str, Any]:
    """A proxy grid for JSON: its shape, spacing, number of active nodes and projection."""
    return {"shape": [int(x) for x in grid.shape], "spacing": float(grid.h), "active": int(grid.active.sum()),
            "projection": grid.method}


def run_record(summary: Any, static_frame: dict[str, Any] | None, writing: float, wall: float) -> dict[str, Any]:
    """The run's totals, writing and wall time.

    Parameters
    ----------
    summary : dict or RunSummary
        ``Scene.summary()``; unused for a static deformation.
    static_frame : dict or None
        A static deformation's one frame record (its totals are the run's).
    writing, wall : float
        Seconds.
    """
    if static_frame is not None:
        reason = static_frame.get("skipped")
        out = {key: static_frame.get(key, 0) for key in COUNTS}
        out.update(frames=1, skipped={reason: 1} if reason else {}, time=dict(static_frame.get("time", {})),
                   warnings={key_of(w): 1 for w in static_frame.get("warnings", [])})
    else:
        out = record(summary, SUMMARY_KEYS)
    out["time"] = {**dict(out.get("time", {})), "writing": writing}
    out["wall"] = wall
    return out


def _files_of(targets: list[Path], suffix: str) -> str:
    names = [t.with_suffix("." + suffix).name for t in targets]
    return names[0] if len(names) == 1 else f"{names[0]} ... {names[-1]}"


def summary_text(out: Path, targets: list[Path], summary: dict[str, Any], *, frames: int | None = None,
                 images: list[Path] | None = None) -> str:
    """The lines printed after a run: files, frames skipped, counts, images, seconds by stage.

    `targets` are the files written (one per frame, or a cache), `frames` the frames they hold
    (default: one per file), `images` the images' files.
    """
    if len(targets) == 1 or frames is None or frames == len(targets):
        files = targets[0].name if len(targets) == 1 else f"{targets[0].name} ... {targets[-1].name}"
    else:
        files = ", ".join(t.name for t in targets)
    count = len(targets) if frames is None else frames
    lines = [f"wrote {count} {'frame' if count == 1 else 'frames'} to {out}{os.sep} ({files})"]
    skipped = summary.get("skipped") or {}
    n_skipped = sum(int(v) for v in skipped.values()) if isinstance(skipped, dict) else int(skipped or 0)
    reasons = ", ".join(f"{v} {k}" for k, v in skipped.items()) if isinstance(skipped, dict) else ""
    lines.append(
        f"  frames {summary.get('frames', count)}: {n_skipped} needed no solve" + (f" ({reasons})" if reasons else "")
    )
    lines.append("  " + ", ".join(f"{key} {summary.get(key, 0)}" for key in COUNTS))
    render = summary.get("render")
    if render is not None:
        movie = f"; movie {render['movie']}" if render["movie"] else ""
        shown = _files_of(images or targets, "png")
        lines.append(f"  images {render['images']} ({shown}): {render['rendered']} rendered, "
                     f"{render['copied']} copied (unchanged){movie}")
    stages = ", ".join(f"{k} {float(v):.2f}" for k, v in summary["time"].items())
    lines.append(f"  time {summary['wall']:.2f} s: {stages}")
    return "\n".join(lines)


def _plain(value: Any) -> Any:
    """json's default: numpy scalars and arrays, paths."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def write_json(path: Path, report: dict[str, Any]) -> None:
    """Write ``report`` to ``path`` atomically, as indented JSON (``-``: to stdout)."""
    from ..io.atomic import write_atomic as _write_atomic

    text = json.dumps(report, indent=2, default=_plain, allow_nan=False) + "\n"
    if str(path) == "-":  # --json -: stdout
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    try:
        _write_atomic(path, lambda fh: fh.write(text.encode("utf-8")))
    except OSError as err:
        raise CommandError(f"{path}: cannot write: {err.strerror or err}") from None
