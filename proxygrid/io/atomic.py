"""Atomic file writes: a whole new file or the old one untouched, never half a file.

Where the target is:

- a regular file, or none yet: a temporary file in its directory, fsynced and moved over it with
  os.replace;
- a symlink: written through, as above on the file it points to (the link stays a link; a dangling
  link gets its file);
- not a regular file (a device, a FIFO) or the file one of this process's standard streams is open
  on (``--json /dev/stdout`` with stdout redirected to a file): written in place, never renamed onto
  (a standard stream is written through its open descriptor, after what it holds).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import stat
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

__all__ = ["commit", "real_target", "temp_path", "write_atomic", "write_atomic_path", "writes_in_place"]


def real_target(target: Path) -> Path:
    """The file a write to `target` replaces: `target`, or where its symlinks lead."""
    target = Path(target)
    return Path(os.path.realpath(target)) if target.is_symlink() else target


def _stream_of(target: Path) -> int | None:
    """The standard stream (1, 2) open on the same file as `target`, if any."""
    try:
        st = os.stat(target)
    except OSError:
        return None
    for fd in (1, 2):
        try:
            other = os.fstat(fd)
        except OSError:
            continue
        if (other.st_dev, other.st_ino) == (st.st_dev, st.st_ino):
            return fd
    return None


def writes_in_place(target: Path) -> bool:
    """Whether `target` is written in place (a device, a FIFO, a standard stream's file)."""
    try:
        mode = os.stat(target).st_mode
    except OSError:
        return False
    if stat.S_ISDIR(mode):
        return False
    return not stat.S_ISREG(mode) or _stream_of(target) is not None


def _write_in_place(target: Path, write: Callable[[IO[bytes]], None]) -> None:
    fd = _stream_of(target)
    if fd is not None:
        stream = sys.stdout if fd == 1 else sys.stderr
        stream.flush()
        with os.fdopen(os.dup(fd), "wb") as fh:
            write(fh)
        return
    with open(target, "wb") as fh:
        write(fh)


def write_atomic(target: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Call ``write(fh)`` on a temporary file next to `target` (through its symlinks), then os.replace
    it over that file; a device, a FIFO or a standard stream's file is written in place.

    The temporary file is flushed and fsynced first, and removed if anything fails (the error is
    raised as it came: OSError for a full disk or a missing permission).
    """
    target = Path(target)
    if writes_in_place(target):
        _write_in_place(target, write)
        return
    real = real_target(target)
    tmp = real.with_name(f".{real.name}.{secrets.token_hex(6)}.tmp")
    try:
        with open(tmp, "xb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, real)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def temp_path(target: Path) -> Path:
    """A new temporary path next to `target` (through its symlinks), with `target`'s suffix (for writers
    that take a path, like USD's, or stream over a run, like the point cache); `commit` moves it."""
    target = Path(target)
    real = real_target(target)
    folder = real.parent
    if writes_in_place(target) and not os.access(folder, os.W_OK):
        folder = Path(os.getcwd())
    return folder / f".{real.stem}.{secrets.token_hex(6)}.tmp{real.suffix}"


def commit(tmp: Path, target: Path) -> None:
    """Move the finished `tmp` over `target` (through its symlinks), or copy its bytes into a
    device, FIFO or standard stream's file; `tmp` is gone either way."""
    target = Path(target)
    try:
        if writes_in_place(target):
            with open(tmp, "rb") as src:
                _write_in_place(target, lambda fh: shutil.copyfileobj(src, fh))
        else:
            os.replace(tmp, real_target(target))
    finally:
        with contextlib.suppress(OSError):
            Path(tmp).unlink()


@contextlib.contextmanager
def write_atomic_path(target: Path) -> Iterator[Path]:
    """A `temp_path` for `target`, committed over it when the block completes, removed when it fails."""
    tmp = temp_path(target)
    try:
        yield tmp
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    commit(tmp, target)
