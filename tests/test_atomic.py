"""Tests of proxygrid.io.atomic: a whole new file or the old one untouched, and no temporary file left."""

import pytest

from proxygrid.io.atomic import write_atomic


def test_writes_the_whole_file(tmp_path):
    target = tmp_path / "out.txt"
    write_atomic(target, lambda fh: fh.write(b"one"))
    write_atomic(target, lambda fh: fh.write(b"two"))
    assert target.read_bytes() == b"two" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_failed_write_keeps_the_old_file_and_leaves_nothing(tmp_path):
    target = tmp_path / "out.txt"
    target.write_bytes(b"old")

    def broken(fh):
        fh.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        write_atomic(target, broken)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(tmp_path / "new.txt", broken)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]
